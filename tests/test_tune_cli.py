"""Tests of ``sea-hri tune`` (sea_hri.app.tune) and of the README's "Your own robot" walkthrough.

Measured: ``sea-hri tune two_link`` with the stiff SEA sidecar below writes gains whose (34) ratio
is 2.0 (least damping ratio 0.109 at 55.6 Hz over the loops without and with one period of latency;
noise figure 6.72 N·m per step); the README walkthrough (ur5, K = 2000, ``--latency 0``) tracks the
circle at 0.33 mm rms before the push and is on the path when the robot is in charge again; it does
not diverge and exits 0.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from sea_hri.app.cli import main
from sea_hri.control import Gains
from sea_hri.control.gains import check_gains
from sea_hri.control.tuning import BETA_DT_MAX, CONDITION_MARGIN, MOTOR_RATE_DT_MAX
from sea_hri.scenario.schema import GAIN_KEYS

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
SEA = """[defaults]
stiffness_Nm_per_rad = 2000.0
rotor_inertia_kgm2 = 0.5
rotor_damping_Nms_per_rad = 2.0
link_damping_Nms_per_rad = 1.0
"""


def test_tune_writes_a_gains_table_that_meets_the_conditions(tmp_path, capsys):
    sea = tmp_path / "stiff.sea.toml"
    sea.write_text(SEA)
    out = tmp_path / "gains.toml"
    assert main(["tune", "two_link", "--sea", str(sea), "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "least-damped mode:" in err and "slowest mode:" in err
    assert "damping bound 0.1 (no latency and 1 period(s) of it): met" in err
    # K = 2000: (62) needs a beta K_theta that carries the q noise to 6.72 N·m per step (bound 0.5 NOT MET)
    noise = float(re.search(r"noise: rms per-step \|dtau\| ([0-9.]+) N\*m", err).group(1))
    assert 0.5 < noise < 13.4
    assert "--latency 1 --link-velocity measured" in out.read_text()  # the command in the header
    doc = tomllib.loads(out.read_text())
    table = doc["controller"]["gains"]
    assert set(table) == set(GAIN_KEYS)
    gains = Gains(**{GAIN_KEYS[k]: (tuple(v) if isinstance(v, list) else v) for k, v in table.items()})
    report = check_gains(gains, 2000.0, 1.0)
    assert report.ok
    # written with 6 significant digits: the margin holds to that precision
    assert all(c.ratio > CONDITION_MARGIN * (1 - 1e-5) for c in report.conditions if c.required)
    assert not check_gains(Gains(), 2000.0, 1.0).ok  # what the table replaces would fail
    # the caps of the search, at the default 1 kHz and B = 0.5 kg·m²
    assert gains.beta * 1e-3 <= BETA_DT_MAX * (1 + 1e-5)
    assert gains.K_theta / 0.5 * 1e-3 <= MOTOR_RATE_DT_MAX * (1 + 1e-5)


def test_tune_with_a_stiffness_tolerance(tmp_path, capsys):
    """The V-A two-link SEAs (K = 50 N·m/rad) known to within 20 %, at the V-A start (q0 = 0 is the stretched,
    singular pose): the conditions hold at K/0.8, and the command in the header carries the option (measured:
    least damping ratio 0.146 over the three plants)."""
    out = tmp_path / "gains.toml"
    args = ["tune", "two_link", "--stiffness-tolerance", "0.2", "--q0", "0.7771", "1.0573", "--out", str(out)]
    assert main(args) == 0
    err = capsys.readouterr().err
    assert "damping bound 0.1 (no latency and 1 period(s) of it, stiffness K and K/(1 +- 0.2)): met" in err
    assert "(lhs >= 2 rhs, stiffness K/(1 - 0.2))" in err
    assert "--stiffness-tolerance 0.2" in out.read_text()
    table = tomllib.loads(out.read_text())["controller"]["gains"]
    gains = Gains(**{GAIN_KEYS[k]: (tuple(v) if isinstance(v, list) else v) for k, v in table.items()})
    assert check_gains(gains, 50.0 / 0.8, 2.5).ok


def test_tune_bad_input_exits_2(tmp_path, capsys):
    assert main(["tune", "two_link", "--rate", "0"]) == 2
    assert "--rate" in capsys.readouterr().err
    assert main(["tune", "two_link", "--latency", "-1"]) == 2
    assert "--latency" in capsys.readouterr().err
    assert main(["tune", "two_link", "--stiffness-tolerance", "0.5"]) == 2
    assert "--stiffness-tolerance" in capsys.readouterr().err
    assert main(["tune", "no_such_robot_xyz"]) == 2


def _walkthrough() -> str:
    text = (ROOT / "README.md").read_text()
    section = text.split("## Your own robot", 1)[1].split("\n## ", 1)[0]
    (block,) = re.findall(r"```bash\n(.*?)```", section, flags=re.S)
    return block


@pytest.mark.slow
def test_readme_walkthrough_runs_verbatim(tmp_path):
    bindir = tmp_path / "bin"
    bindir.mkdir()
    shim = bindir / "sea-hri"
    shim.write_text(f'#!/bin/sh\nexec "{sys.executable}" -m sea_hri "$@"\n')
    shim.chmod(0o755)
    env = dict(os.environ, PATH=f"{bindir}{os.pathsep}{os.environ['PATH']}", PYTHONPATH=str(ROOT))
    work = tmp_path / "work"
    work.mkdir()
    done = subprocess.run(
        ["bash", "-e", "-c", _walkthrough()], cwd=work, env=env, capture_output=True, text=True, timeout=900
    )
    assert done.returncode == 0, done.stdout + done.stderr
    import json

    summary = json.loads((work / "runs" / "my_arm" / "summary.json").read_text())
    assert not summary["diverged"]
    assert summary["plant_dt_source"].startswith("default")
    assert summary["tracking_error"]["phases"]["before_push"]["rms"] < 6.6e-4  # measured 3.29e-4 m
    assert summary["tracking_error"]["back_on_path_after_s"] is not None
    # measured 0.000 s: within the path tolerance when the robot is in charge again (0.119 s with the old search)
    assert summary["tracking_error"]["back_on_path_after_s"] < 0.12
