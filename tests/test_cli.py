"""The ``sea-hri`` command: exit codes, messages, outputs."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from sea_hri.app.cli import EXIT_FAILED, EXIT_OK, EXIT_USAGE, build_parser, main

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"


def test_help_teaches(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--help"]) == EXIT_OK
    out = capsys.readouterr().out
    for text in (
        "examples:",
        "exit codes:",
        "sea-hri run scenarios/paper_fig6.toml",
        "check-gains",
        "robots",
        "show",
        "2    usage or configuration error",
    ):
        assert text in out
    assert main(["run", "--help"]) == EXIT_OK
    assert "--out DIR" in capsys.readouterr().out


def test_usage_errors_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert main([]) == EXIT_USAGE
    assert main(["frobnicate"]) == EXIT_USAGE
    assert main(["run"]) == EXIT_USAGE
    assert main(["run", "no_such_scenario.toml"]) == EXIT_USAGE
    assert "not found" in capsys.readouterr().err


def test_config_error_names_the_key(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text((SCENARIOS / "paper_fig6.toml").read_text().replace("t1_s = 8.5", "t1 = 8.5"))
    assert main(["run", str(bad), "--out", str(tmp_path / "out")]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert "human.t1" in err and "bad.toml" in err
    assert not (tmp_path / "out").exists()


def test_run_writes_outputs_and_prints_a_summary(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "fig6"
    code = main(["run", str(SCENARIOS / "paper_fig6.toml"), "--out", str(out), "--duration", "0.2", "--plot"])
    assert code == EXIT_OK
    text = capsys.readouterr().out
    assert "paper_fig6" in text and "wall" in text and "tracking error" in text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["steps"] == 200 and summary["diverged"] is False
    assert (out / "log.npz").stat().st_size > 0
    assert (out / "task_space.png").stat().st_size > 0 and (out / "torque.png").stat().st_size > 0


def test_run_by_shipped_name_with_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "paper_fig14", "--out", str(tmp_path / "f14"), "--duration", "0.1", "--json"]) == EXIT_OK
    summary = json.loads(capsys.readouterr().out)
    assert summary["controller"] == "hard_switch" and summary["steps"] == 100


def test_diverged_run_exits_1(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    text = (SCENARIOS / "paper_fig14.toml").read_text()
    assert "rotor_inertia_kgm2 = 0.5 " in text
    text = text.replace("rotor_inertia_kgm2 = 0.5 ", "rotor_inertia_kgm2 = 0.05 ")  # K_theta T / B = 2.4: unstable
    text = text.replace('kind = "hard_switch"', 'kind = "hard_switch"\nsaturate = false')  # no torque limit
    path = tmp_path / "unstable.toml"
    path.write_text(text)
    assert main(["run", str(path), "--out", str(tmp_path / "u"), "--duration", "0.5"]) == EXIT_FAILED
    assert "DIVERGED" in capsys.readouterr().out
    assert json.loads((tmp_path / "u" / "summary.json").read_text())["diverged"] is True


def test_check_gains_exit_codes(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check-gains", str(SCENARIOS / "paper_fig7_well_tuned.toml")]) == EXIT_OK
    out = capsys.readouterr().out
    assert "(34)" in out and "(62c)" in out and "margin" in out and "gains OK" in out
    assert main(["check-gains", str(SCENARIOS / "paper_fig7_very_small.toml")]) == EXIT_FAILED
    assert "VIOLATE" in capsys.readouterr().out


def test_violated_gains_refused_at_run(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    text = (
        (SCENARIOS / "paper_fig7_very_small.toml")
        .read_text()
        .replace("allow_unstable_gains = true", "allow_unstable_gains = false")
    )
    path = tmp_path / "refused.toml"
    path.write_text(text)
    assert main(["run", str(path), "--out", str(tmp_path / "r"), "--duration", "0.1"]) == EXIT_FAILED
    err = capsys.readouterr().err
    assert err.count("stability conditions") == 1, err  # said once
    assert "[controller.config] allow_unstable_gains = true" in err and "=True" not in err  # the TOML key


def test_listings(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["robots"]) == EXIT_OK
    out = capsys.readouterr().out
    assert "two_link" in out and "one_joint" in out and "ur5" in out and "talos" in out
    assert main(["scenarios"]) == EXIT_OK
    out = capsys.readouterr().out
    assert "paper_fig6" in out and "panda_obstacle" in out


def test_show_exits_after_seconds(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["show", "two_link", "--seconds", "0", "--port", "0"]) == EXIT_OK
    assert "http://127.0.0.1:" in capsys.readouterr().out
    assert main(["show", "no_such_robot", "--seconds", "0"]) == EXIT_USAGE


def test_drive_subcommand_is_registered() -> None:
    parser = build_parser()
    choices = next(a for a in parser._actions if a.dest == "command").choices
    assert {"run", "check-gains", "robots", "show", "scenarios"} <= set(choices)
    assert "drive" in choices


def test_python_dash_m() -> None:
    proc = subprocess.run([sys.executable, "-m", "sea_hri", "--help"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and "exit codes:" in proc.stdout
    proc = subprocess.run(
        [sys.executable, "-m", "sea_hri", "run", "nope.toml"], capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 2 and "sea-hri: error:" in proc.stderr


def test_every_subcommand_help_is_written_for_users() -> None:
    import argparse

    from sea_hri.app.cli import build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    assert {"run", "check-gains", "drive", "tune", "sweep", "plot-sweep", "replay", "play"} <= set(sub.choices)
    for name, parser in sub.choices.items():
        text = (parser.description or "") + (parser.epilog or "")
        assert parser.description and not any(m in text for m in (":func:", ":class:", ":mod:", "``")), name
        for action in parser._actions:
            assert action.help, f"{name} {action.dest}: no help"


def test_view_options_need_view(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "paper_fig6", "--port", "7123", "--out", str(tmp_path)]) == EXIT_USAGE
    assert "--port: needs --view" in capsys.readouterr().err
