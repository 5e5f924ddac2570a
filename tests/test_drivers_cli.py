"""``sea-hri drive``: register() adds the subcommand; a dry run on emulated drives writes log + summary."""

import argparse
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

from sea_hri.app.drive import main, register
from sea_hri.drivers import read_blackbox

ROOT = Path(__file__).resolve().parents[1]


def test_register_adds_drive_subcommand():
    parser = argparse.ArgumentParser(prog="sea-hri")
    sub = parser.add_subparsers(dest="command")
    register(sub)
    args = parser.parse_args(["drive", "x.toml", "--dry-run", "--duration", "0.5", "--out", "d"])
    assert args.command == "drive" and args.dry_run and args.duration == 0.5 and args.out == "d"
    assert callable(args.func)


def test_dry_run_end_to_end(tmp_path, capsys):
    out = tmp_path / "run"
    rc = main(
        [
            "drive",
            str(ROOT / "drives" / "one_joint_pd_emulated.toml"),
            "--dry-run",
            "--duration",
            "0.5",
            "--out",
            str(out),
        ]
    )
    text = capsys.readouterr().out
    assert rc == 0, text

    def no_nan(name):
        raise AssertionError(f"summary.json is not valid JSON: {name}")

    summary = json.loads((out / "summary.json").read_text(), parse_constant=no_nan)
    assert summary["stopped"] is False and summary["records"] == 501
    assert summary["tracking"]["max_abs_err_after_1s_rad"] == "nan"  # a 0.5 s run has no "after 1 s"
    log = read_blackbox(out / "blackbox.bin")
    assert log.records == 501 and log.meta["dry_run"] is True
    assert summary["blackbox"]["dropped"] == 0 and 1 <= summary["blackbox"]["max_fill"] <= 501
    assert "dropped 0" in text
    assert summary["tracking"]["max_abs_err_rad"] < 0.1
    assert "virtual clock" in text


def test_bad_config_exit_code_2(tmp_path, capsys):
    p = tmp_path / "bad.toml"
    p.write_text('robot = "one_joint"\n[[drives]]\njoint = "joint"\nnode_id = 3\nspeed = 1\n')
    assert main(["drive", str(p), "--dry-run"]) == 2
    assert "drives[0].speed" in capsys.readouterr().err


def test_no_drives_on_the_bus_exit_code_2(tmp_path, capsys):
    p = tmp_path / "hw.toml"
    p.write_text(
        'robot = "one_joint"\n[bus]\ninterface = "virtual"\nchannel = "nobody-here"\n'
        '[driver]\nsdo_timeout_s = 0.05\n[[drives]]\njoint = "joint"\nnode_id = 3\n'
        '[controller]\nkind = "pd"\ntrajectory = { kind = "constant", x_rad = [0.0] }\n'
    )
    assert main(["drive", str(p), "--duration", "0.1", "--out", str(tmp_path / "o")]) == 2
    assert "node 3" in capsys.readouterr().err


def test_scenario_dry_run_needs_a_force_sensor_for_force_intent(tmp_path, capsys):
    """paper_fig6 uses intent "force": the SEA drives measure τ_o, not f_e, so the controller refuses to
    start and the supervisor stops cleanly (exit 1), with the reason in the summary."""
    p = tmp_path / "fig6.toml"
    p.write_text(
        f'scenario = "{ROOT / "scenarios" / "paper_fig6.toml"}"\n[loop]\nperiod_s = 0.001\n'
        '[[drives]]\njoint = "joint1"\nnode_id = 3\n[[drives]]\njoint = "joint2"\nnode_id = 4\n'
    )
    out = tmp_path / "o"
    assert main(["drive", str(p), "--dry-run", "--duration", "0.2", "--out", str(out)]) == 1
    summary = json.loads((out / "summary.json").read_text())
    assert summary["reason"] == "CONTROLLER_ERROR" and "f_e" in summary["detail"]


def test_sigterm_is_the_emergency_stop(tmp_path):
    """SIGTERM (or SIGINT) presses the e-stop: the joints go to motor hold, the run ends with exit code 1."""

    out = tmp_path / "o"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "sea_hri.app.drive",
            "drive",
            str(ROOT / "drives" / "one_joint_pd_emulated.toml"),
            "--dry-run",
            "--duration",
            "60",
            "--out",
            str(out),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    bb = out / "blackbox.bin"
    t_end = time.monotonic() + 60
    while time.monotonic() < t_end and (not bb.exists() or bb.stat().st_size < 200 * 18 * 8):  # ~200 cycles
        time.sleep(0.02)
    proc.send_signal(signal.SIGTERM)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 1, stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["reason"] == "ESTOP" and "SIGTERM" in summary["detail"]
    log = read_blackbox(bb)
    stop = int(summary["stop_cycle"])
    assert log["stopped"][stop, 0] == 1 and log["stopped"][stop - 1, 0] == 0


def test_calibrate_writes_a_calibration_the_config_takes(tmp_path, capsys):
    import tomllib

    from sea_hri.drivers.calibration import JointCalibration

    rc = main(["drive", str(ROOT / "drives" / "two_link_pd_emulated.toml"), "--dry-run", "--calibrate", "--out",
               str(tmp_path)])  # fmt: skip
    text = capsys.readouterr().out
    assert rc == 0, text
    assert text.count("ok   ") == 6 and "FAIL" not in text  # 3 checks x 2 joints
    doc = tomllib.loads((tmp_path / "calibration.toml").read_text())
    cals = [JointCalibration.from_mapping(d["calibration"]) for d in doc["drives"]]
    assert [d["joint"] for d in doc["drives"]] == ["joint1", "joint2"]
    assert all(abs(c.encoder_offset_counts) <= 5 for c in cals)  # the emulator's encoders read offset 0
