"""Throughput of ``sea-hri sweep``: runs per minute with 1 and 2 workers, the per-task overhead, 64 cores on paper.

Run: ``python benchmarks/sweep_throughput.py [--points 8] [--duration 2.0] [--noops 200] [--repeat 2]``.

The same sweep (the paper's Fig. 6 run, ``--duration`` s of it, over β × ψ_q(0)) runs on a ``LocalCluster`` of
1 worker, then of 2 (one thread each, processes), ``--repeat`` times in turn, each into a fresh directory.
Printed per cluster: its start-up time, the sweep's wall time and runs per minute, the mean time of a task
inside the worker (``task_wall_s``: parse, build, simulate, summarize; ``task_cpu_s`` its CPU time) and of its
simulation alone (``wall_time_s``), and the Dask overhead per point: ``workers × wall / points − mean task
time`` (what a worker slot spends per point outside the task: scheduling, transfer, collecting the row). Then
``--noops`` empty tasks measure the scheduler's own cost: the round trip of one task at a time, and the
throughput of many at once.

From those, the expected throughput of a 64-core cluster (one worker per core, a core each), with the
arithmetic shown: ``64 × 60 / (task CPU time + overhead)`` runs per minute, bounded by the scheduler's
empty-task rate. The machine's load (``os.getloadavg``) is printed before and after: the figures are only as
quiet as the machine.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

from sea_hri.sweep.dask import dask_client, read_results, run_sweep
from sea_hri.sweep.spec import parse_sweep

ROOT = Path(__file__).resolve().parent.parent


def _noop(i: int) -> int:
    return i


def _load() -> str:
    one, five, fifteen = os.getloadavg()
    return f"load average {one:.2f}, {five:.2f}, {fifteen:.2f} on {os.cpu_count()} cores"


def _spec(points: int, duration_s: float):
    betas = [100.0 + 10.0 * i for i in range(max(1, points // 2))]
    psi = [0.9, 1.0] if points >= 2 else [1.0]
    doc = {
        "name": "throughput",
        "base": str(ROOT / "scenarios" / "paper_fig6.toml"),
        "axes": {"controller.gains.beta_per_s": betas, "estimates.psi_q_fraction": psi},
        "set": {"simulation.duration_s": duration_s},
    }
    return parse_sweep(doc, path=ROOT / "benchmarks" / "throughput.toml")


def _noops(client, n: int) -> tuple[float, float]:
    """(round trip of one empty task at a time [s], empty tasks per second when submitted at once)."""
    client.submit(_noop, -1, pure=False).result()  # warm
    t0 = time.perf_counter()
    for i in range(n):
        client.submit(_noop, i, pure=False).result()
    round_trip = (time.perf_counter() - t0) / n
    t0 = time.perf_counter()
    client.gather(client.map(_noop, range(n), pure=False))
    rate = n / (time.perf_counter() - t0)
    return round_trip, rate


def measure(workers: int, points: int, duration_s: float, n_noops: int) -> dict[str, float]:
    spec = _spec(points, duration_s)
    t0 = time.perf_counter()
    with dask_client(workers=workers) as client:
        startup = time.perf_counter() - t0
        with tempfile.TemporaryDirectory() as out:
            t1 = time.perf_counter()
            report = run_sweep(spec, out, client=client, progress=False)
            wall = time.perf_counter() - t1
            rows = read_results(Path(out) / "results.parquet")
        round_trip, rate = _noops(client, n_noops)
    if report.failed:
        raise SystemExit(f"{report.failed} points failed: {rows[0]['error']}")
    task = statistics.mean(r["task_wall_s"] for r in rows)
    cpu = statistics.mean(r["task_cpu_s"] for r in rows)
    sim = statistics.mean(r["wall_time_s"] for r in rows)
    return {
        "workers": workers,
        "points": len(rows),
        "startup_s": startup,
        "wall_s": wall,
        "runs_per_min": 60.0 * len(rows) / wall,
        "task_s": task,
        "cpu_s": cpu,
        "sim_s": sim,
        "overhead_s": workers * wall / len(rows) - task,
        "noop_round_trip_s": round_trip,
        "noop_per_s": rate,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--points", type=int, default=8, help="points of the sweep (even; default 8)")
    parser.add_argument("--duration", type=float, default=2.0, help="simulated seconds per point (default 2)")
    parser.add_argument("--noops", type=int, default=200, help="empty tasks for the scheduler's cost")
    parser.add_argument("--repeat", type=int, default=2, help="rounds of (1 worker, 2 workers); best kept")
    args = parser.parse_args(argv)
    print(f"before: {_load()}")
    results = [measure(w, args.points, args.duration, args.noops) for _ in range(args.repeat) for w in (1, 2)]
    print(f"after:  {_load()}")
    print(f"sweep: paper_fig6, {args.duration:g} s simulated per point, {results[0]['points']} points")
    print(
        f"{'workers':>7} {'start [s]':>9} {'wall [s]':>8} {'runs/min':>8} {'task [s]':>8} {'cpu [s]':>7} "
        f"{'sim [s]':>7} {'overhead/pt [s]':>15} {'empty task rt [ms]':>18} {'empty tasks/s':>13}"
    )
    for r in results:
        print(
            f"{r['workers']:>7d} {r['startup_s']:>9.2f} {r['wall_s']:>8.2f} {r['runs_per_min']:>8.1f} "
            f"{r['task_s']:>8.3f} {r['cpu_s']:>7.3f} {r['sim_s']:>7.3f} {r['overhead_s']:>15.3f} "
            f"{1e3 * r['noop_round_trip_s']:>18.2f} {r['noop_per_s']:>13.0f}"
        )
    one = max((r for r in results if r["workers"] == 1), key=lambda r: r["runs_per_min"])
    two = max((r for r in results if r["workers"] == 2), key=lambda r: r["runs_per_min"])
    print(
        f"best of {args.repeat}: 1 worker {one['runs_per_min']:.1f} runs/min, 2 workers {two['runs_per_min']:.1f} "
        f"runs/min: {two['runs_per_min'] / one['runs_per_min']:.2f}x (2.00x is linear)"
    )
    # 64 cores on paper: one worker per core, a core to itself: a task costs its CPU time (measured here
    # while the machine was shared, its wall time is longer), plus the dispatch overhead of the 1-worker run
    overhead = max(one["overhead_s"], 0.0)
    per_point = one["cpu_s"] + overhead
    linear = 64 * 60.0 / per_point
    rate = max(r["noop_per_s"] for r in results)
    bound = 60.0 * rate
    print(
        f"a task on a core to itself: {one['cpu_s']:.3f} s CPU + {overhead:.3f} s overhead = {per_point:.3f} s "
        f"-> {60.0 / per_point:.1f} runs/min per worker"
    )
    print(
        f"64 cores (on paper): 64 x 60 s / {per_point:.3f} s = {linear:.0f} runs/min = {linear / 60:.1f} tasks/s; "
        f"the scheduler here ran {rate:.0f} empty tasks/s ({bound:.0f}/min): it would be {100 * linear / bound:.0f} % "
        f"busy -> expected {min(linear, bound):.0f} runs/min"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
