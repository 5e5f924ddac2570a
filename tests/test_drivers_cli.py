"""``sea-hri drive``: register() adds the subcommand; a dry run on emulated drives writes log + summary."""

import argparse
import json
import shutil
from pathlib import Path

import pytest

from sea_hri.drivers import read_blackbox
from sea_hri.drivers.cli import main, register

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
    rc = main(["drive", str(ROOT / "drives" / "one_joint_pd_emulated.toml"), "--dry-run", "--duration", "0.5",
               "--out", str(out)])
    text = capsys.readouterr().out
    assert rc == 0, text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["stopped"] is False and summary["records"] == 501
    log = read_blackbox(out / "blackbox.bin")
    assert log.records == 501 and log.meta["dry_run"] is True
    assert summary["tracking"]["max_abs_err_rad"] < 0.1
    assert "virtual clock" in text


def test_bad_config_exit_code_2(tmp_path, capsys):
    p = tmp_path / "bad.toml"
    p.write_text('robot = "one_joint"\n[[drives]]\njoint = "joint"\nnode_id = 3\nspeed = 1\n')
    assert main(["drive", str(p), "--dry-run"]) == 2
    assert "drives[0].speed" in capsys.readouterr().err


def test_no_drives_on_the_bus_exit_code_2(tmp_path, capsys):
    p = tmp_path / "hw.toml"
    p.write_text('robot = "one_joint"\n[bus]\ninterface = "virtual"\nchannel = "nobody-here"\n'
                 '[driver]\nsdo_timeout_s = 0.05\n[[drives]]\njoint = "joint"\nnode_id = 3\n'
                 '[controller]\nkind = "pd"\ntrajectory = { kind = "constant", x = [0.0] }\n')
    assert main(["drive", str(p), "--duration", "0.1", "--out", str(tmp_path / "o")]) == 2
    assert "node 3" in capsys.readouterr().err
