"""Sweeps on Dask: a 4-point sweep on a 2-worker LocalCluster (loopback only), one row per point in
results.parquet, a failing point recorded, a rerun resuming, foreign results refused."""

from __future__ import annotations

import os
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from sea_hri.app import sweep as app_sweep
from sea_hri.app.cli import main
from sea_hri.core.errors import ConfigError
from sea_hri.sweep import dask as sweep_dask
from sea_hri.sweep.dask import RESULTS_FILE, dask_client, read_results, run_sweep
from sea_hri.sweep.plot import input_columns
from sea_hri.sweep.spec import load_sweep, parse_sweep

BASE = str(Path(__file__).resolve().parent.parent / "scenarios" / "paper_fig6.toml")
DURATION_S = 0.2  # the tasks are short: the test is about the plumbing


def write_sweep(path: Path, betas: list[float], psi: list[float] = [0.9, 1.0]) -> Path:  # noqa: B006
    path.write_text(
        f'base = "{BASE}"\n[axes]\n"controller.gains.beta_per_s" = {betas}\n"estimates.psi_q_fraction" = {psi}\n'
        f'[set]\n"simulation.duration_s" = {DURATION_S}\n'
    )
    return path


@pytest.fixture(scope="module")
def client():
    with dask_client(workers=2) as c:
        yield c


def test_the_local_cluster_is_two_single_threaded_processes_on_loopback(client) -> None:
    info = client.scheduler_info()
    workers = info["workers"]
    assert len(workers) == 2
    assert all(w["nthreads"] == 1 for w in workers.values())
    assert info["address"].startswith("tcp://127.0.0.1:")
    assert all(a.startswith("tcp://127.0.0.1:") for a in workers)
    # the scheduler's HTTP server (health, metrics; a dashboard only with bokeh) on loopback too
    sockets = client.cluster.scheduler.http_server._sockets.values()
    assert sockets and all(s.getsockname()[0] == "127.0.0.1" for s in sockets)


def test_four_points_one_failing_recorded_then_resumed(tmp_path: Path, client) -> None:
    spec = load_sweep(write_sweep(tmp_path / "s.toml", [100.0, -1.0]))
    out = tmp_path / "out"
    report = run_sweep(spec, out, client=client, progress=False)
    assert (report.points, report.ran, report.skipped, report.failed) == (4, 4, 0, 2)
    assert report.errors == (("ConfigError: controller.gains.beta_per_s = -1.0 must be finite and > 0", 2),)
    rows = read_results(out / RESULTS_FILE)
    assert [r["index"] for r in rows] == [0, 1, 2, 3]
    assert [r["point_id"] for r in rows] == [p.point_id for p in spec.points()]
    assert [(r["controller.gains.beta_per_s"], r["estimates.psi_q_fraction"]) for r in rows] == [
        (100.0, 0.9),
        (100.0, 1.0),
        (-1.0, 0.9),
        (-1.0, 1.0),
    ]
    ok, bad = rows[:2], rows[2:]
    assert all(r["status"] == "ok" and r["error"] is None and r["steps"] == 200 for r in ok)
    assert all(r["torque.peak_abs_Nm"] > 0 and r["wall_time_s"] > 0 for r in ok)
    assert ok[0]["tracking.before_push.rms"] != ok[1]["tracking.before_push.rms"]  # the inputs reached the runs
    assert all(r["status"] == "failed" and "controller.gains.beta_per_s" in r["error"] for r in bad)
    assert all(r["torque.peak_abs_Nm"] is None for r in bad)
    assert (out / "sweep.toml").read_text() == (tmp_path / "s.toml").read_text()
    assert input_columns(out / RESULTS_FILE) == ["controller.gains.beta_per_s", "estimates.psi_q_fraction"]

    # a rerun: nothing is run again (failed points neither), the file is the same
    again = run_sweep(spec, out, client=client, progress=False)
    assert (again.ran, again.skipped, again.failed) == (0, 4, 2)
    assert read_results(out / RESULTS_FILE) == rows

    # an interrupted sweep: the missing point alone is run
    table = pq.read_table(out / RESULTS_FILE)
    pq.write_table(table.slice(1), out / RESULTS_FILE)
    resumed = run_sweep(spec, out, client=client, progress=False)
    assert (resumed.ran, resumed.skipped) == (1, 3)
    new = read_results(out / RESULTS_FILE)
    assert new[0]["torque.peak_abs_Nm"] == rows[0]["torque.peak_abs_Nm"]  # deterministic runs
    assert [r["task_wall_s"] for r in new[1:]] == [r["task_wall_s"] for r in rows[1:]]  # the others not rerun

    # --retry-failed runs the failed points again (they fail again)
    retried = run_sweep(spec, out, client=client, progress=False, retry_failed=True)
    assert (retried.ran, retried.skipped, retried.failed) == (2, 2, 2)


def test_results_of_another_sweep_are_refused(tmp_path: Path, client) -> None:
    out = tmp_path / "out"
    run_sweep(load_sweep(write_sweep(tmp_path / "a.toml", [100.0], [1.0])), out, client=client, progress=False)
    other = load_sweep(write_sweep(tmp_path / "b.toml", [150.0], [1.0]))
    with pytest.raises(ConfigError, match="not in the sweep") as info:
        run_sweep(other, out, client=client, progress=False)
    assert info.value.key == "--out"


def test_a_lost_task_is_a_failed_row(tmp_path: Path, client, monkeypatch: pytest.MonkeyPatch) -> None:
    """A task that raises in Dask itself (not inside run_point) is still a row, never fatal."""

    def broken(*_: object) -> dict:
        raise RuntimeError("worker lost")

    monkeypatch.setattr(sweep_dask, "run_point", broken)
    spec = parse_sweep(
        {"base": BASE, "axes": {"estimates.psi_q_fraction": [1.0]}, "set": {"simulation.duration_s": 0.1}},
        path=tmp_path / "c.toml",
    )
    report = run_sweep(spec, tmp_path / "out", client=client, progress=False)
    (row,) = read_results(report.results)
    assert report.failed == 1 and row["status"] == "failed" and row["error"] == "RuntimeError: worker lost"


def test_cli_sweep_on_its_own_two_worker_cluster_and_resume(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The issue's command: ``sea-hri sweep SWEEP.toml --out DIR --workers 2``, then the same again."""
    assert app_sweep.RESULTS_FILE == RESULTS_FILE
    path = write_sweep(tmp_path / "s.toml", [100.0, 150.0])
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--workers", "2"]) == 0
    printed = capsys.readouterr().out
    assert "4 points, 4 run now on 2 local workers, 0 already done, 0 failed" in printed
    rows = read_results(out / RESULTS_FILE)
    assert len(rows) == 4 and all(r["status"] == "ok" for r in rows)
    assert len({r["worker"] for r in rows}) == 2  # both workers took points
    assert (
        main(
            ["sweep", str(path), "--out", str(out), "--plot", "torque.peak_step_Nm", "--x", "estimates.psi_q_fraction"]
        )
        == 0
    )
    printed = capsys.readouterr().out
    assert "4 points, none to run, 4 already done, 0 failed" in printed and ".png" in printed


def test_cli_usage_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = write_sweep(tmp_path / "s.toml", [100.0])
    assert main(["sweep", str(path)]) == 2  # --out is required
    assert main(["sweep", str(path), "--out", str(tmp_path), "--workers", "0"]) == 2
    assert main(["sweep", str(path), "--out", str(tmp_path), "--workers", "1", "--scheduler", "tcp://x:1"]) == 2
    assert main(["sweep", str(tmp_path / "none.toml"), "--out", str(tmp_path)]) == 2
    assert main(["plot-sweep", str(tmp_path), "--figure", "x", "--x", "y"]) == 2
    err = capsys.readouterr().err
    assert "no results.parquet" in err


def test_cli_exits_1_when_every_point_failed(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = write_sweep(tmp_path / "s.toml", [-1.0], [1.0])
    assert main(["sweep", str(path), "--out", str(tmp_path / "out"), "--workers", "1"]) == 1
    printed = capsys.readouterr().out
    assert "1 point, 1 run now on 1 local worker, 0 already done, 1 failed" in printed
    assert "failed (1 point): ConfigError: controller.gains.beta_per_s = -1.0" in printed


def test_cli_sweep_on_an_existing_scheduler(tmp_path: Path, client, capsys: pytest.CaptureFixture[str]) -> None:
    """``--scheduler tcp://HOST:PORT``: the points run on that scheduler's workers (here the fixture's, loopback)."""
    address = client.scheduler.address
    assert address.startswith("tcp://127.0.0.1:")
    path = write_sweep(tmp_path / "s.toml", [100.0], [0.9, 1.0])
    assert main(["sweep", str(path), "--out", str(tmp_path / "out"), "--scheduler", address]) == 0
    assert f"2 points, 2 run now on scheduler {address}" in capsys.readouterr().out
    workers = {r["worker"].split(":")[1] for r in read_results(tmp_path / "out" / RESULTS_FILE)}
    assert workers <= {str(pid) for pid in client.run(os.getpid).values()}
    with (
        pytest.raises(ConfigError, match="cannot connect") as info,
        dask_client(scheduler="tcp://127.0.0.1:1", timeout_s=1),
    ):
        pass
    assert info.value.key == "--scheduler"
