"""A force-intent scenario (paper V-A, Fig. 6) through the drivers: f_e from an emulated ATI Net F/T on
loopback that measures the push the emulated human applies to the arm, read beside the drives each SYNC."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from sea_hri.app.drive import run_drive
from sea_hri.core.errors import ConfigError
from sea_hri.drivers.config import load_drive_config
from sea_hri.drivers.ftsensor.task_force import TaskForceConfig
from sea_hri.drivers.rt.blackbox import read_blackbox

ROOT = Path(__file__).resolve().parents[1]


def fig6_with_an_early_push(tmp_path, t1=0.3, t2=0.8):
    """paper_fig6 with the push (5, 5) N moved to [t1, t2] s, run through drives/paper_fig6_emulated.toml."""
    text = (ROOT / "scenarios" / "paper_fig6.toml").read_text()
    text = text.replace("t1_s = 8.5", f"t1_s = {t1}").replace("t2_s = 11.6", f"t2_s = {t2}")
    (tmp_path / "fig6.toml").write_text(
        text.replace('source = "two_link"', f'source = "{ROOT / "robots" / "two_link.toml"}"')
    )
    drive = (ROOT / "drives" / "paper_fig6_emulated.toml").read_text()
    (tmp_path / "drive.toml").write_text(drive.replace('"../scenarios/paper_fig6.toml"', '"fig6.toml"'))
    return load_drive_config(tmp_path / "drive.toml")


def test_force_intent_scenario_runs_through_the_drivers(tmp_path):
    cfg = fig6_with_an_early_push(tmp_path)
    run = run_drive(cfg, dry_run=True, duration_s=1.2, out_dir=tmp_path / "out")
    assert not run.result.stopped, (run.result.reason, run.result.detail)
    bb = read_blackbox(run.blackbox_path)
    t, f_e, w = bb["t"][:, 0], bb["f_e"], bb["w"][:, 0]
    # the sensor measures the push, SYNC-aligned: (5, 5) N while held, 0 outside, to a count (1e-6 N)
    held = (t > 0.31) & (t < 0.79)
    np.testing.assert_allclose(f_e[held], 5.0, atol=1e-5)
    np.testing.assert_allclose(f_e[t < 0.29], 0.0, atol=1e-5)
    # and the controller hands over to the human while pushed (intent "force", R_N = 2 < |f_e|)
    print(f"w before the push {w[t < 0.29].min():.3f}, during it min {w[held].min():.3f}")
    assert w[t < 0.29].min() > 0.99 and w[held].min() < 0.05
    assert run.summary["w"]["fraction_robot_in_charge"] < 0.8


def test_a_stale_force_sensor_stops_the_robot(tmp_path, monkeypatch):
    """The emulated sensor stops sending after cycle 200: the first SYNC without its record is a fault."""
    import sea_hri.app.drive as drive_mod

    made = []

    class Recorded(drive_mod.EmulatedNetFT):
        def __init__(self, *a, **kw):
            super().__init__(*a, **kw)
            made.append(self)

    monkeypatch.setattr(drive_mod, "EmulatedNetFT", Recorded)

    def on_cycle(k, m, out):
        if k == 200:
            made[0].pause()

    cfg = fig6_with_an_early_push(tmp_path)
    run = run_drive(cfg, dry_run=True, duration_s=0.5, out_dir=tmp_path / "out", on_cycle=on_cycle)
    assert run.result.reason.name == "DRIVE_FAULT" and "force_sensor: 0xFF21" in run.result.detail
    assert run.result.stop_cycle == 201


def test_force_sensor_keys_are_checked(tmp_path):
    cfg = fig6_with_an_early_push(tmp_path)
    assert cfg.force_axes.axes == (0, 2) and cfg.force_sensor.force_limit_N == 100.0
    with pytest.raises(ConfigError, match="axes"):
        TaskForceConfig((0, 3))
    with pytest.raises(ConfigError, match="rotation"):
        TaskForceConfig((0, 1), ((2.0, 0, 0), (0, 1, 0), (0, 0, 1)))
    bad = (tmp_path / "drive.toml").read_text().replace("axes = [0, 2]", "axes = [0.5]")
    (tmp_path / "bad.toml").write_text(bad)
    with pytest.raises(ConfigError, match="force_sensor.axes"):
        load_drive_config(tmp_path / "bad.toml")
    assert replace(cfg.force_sensor, host="127.0.0.1").host == "127.0.0.1"
