"""The ``sweep`` and ``plot-sweep`` subcommands: families of runs on Dask, and their figures.

``sea-hri sweep SWEEP.toml --out DIR [--workers N | --scheduler tcp://HOST:PORT] [--retry-failed]`` runs every
point of a sweep file (:mod:`sea_hri.sweep.spec`) not yet in ``DIR/results.parquet``, one Dask task each
(:mod:`sea_hri.sweep.dask`); ``--plot FIGURE --x KEY [--y KEY]`` draws a figure after. ``sea-hri plot-sweep DIR
--figure FIGURE [--figure ...] --x KEY [--y KEY]`` draws lines over one input or heatmaps over two
(:mod:`sea_hri.sweep.plot`). Exit codes as ``sea-hri run``: 0 every point ran (a failed point is still 0 unless
every point failed: 1), 2 a bad sweep file or option.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ..core.errors import ConfigError

# the sweep modules are imported in the commands, not here: pyarrow and the runner add ~0.15 s to every command
RESULTS_FILE = "results.parquet"  # sea_hri.sweep.dask.RESULTS_FILE (tested equal)

_EXAMPLES = """\
examples:
  sea-hri sweep sweeps/demo.toml --out runs/demo                 # a LocalCluster, one worker per core
  sea-hri sweep sweeps/demo.toml --out runs/demo --workers 2     # resumes: finished points are not rerun
  sea-hri sweep sweeps/robustness.toml --out runs/rob --scheduler tcp://10.0.0.5:8786
  sea-hri plot-sweep runs/demo --figure torque.peak_abs_Nm --x controller.gains.beta_per_s
  sea-hri plot-sweep runs/demo --figure tracking.before_push.rms --x controller.gains.beta_per_s \\
      --y estimates.psi_q_fraction
"""


def _n(count: int, word: str) -> str:
    return f"{count} {word}{'' if count == 1 else 's'}"


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {text}")
    return value


def _need_extra(exc: ImportError) -> ConfigError:
    return ConfigError(
        f"sea-hri sweep needs Dask and pyarrow ({exc}): pip install 'sea-hri[sweep]' "
        "(or: pip install 'dask[distributed]' pyarrow)",
        key="sweep",
    )


def _plot(directory: Path, figures: list[str], x: str | None, y: str | None, out: str | None) -> Path:
    try:
        from ..sweep.plot import plot_sweep
    except ImportError as exc:
        raise _need_extra(exc) from exc

    if x is None:
        raise ConfigError("plotting needs --x KEY (an input of the sweep)", key="--x")
    return plot_sweep(directory / RESULTS_FILE, figures, x, y, out)


def _cmd_sweep(args: argparse.Namespace) -> int:
    try:
        import distributed  # noqa: F401  (imported by the runner when the cluster starts)

        from ..sweep.dask import run_sweep
        from ..sweep.spec import load_sweep
    except ImportError as exc:
        raise _need_extra(exc) from exc

    spec = load_sweep(args.sweep)
    if args.plot and args.x is None:
        raise ConfigError("--plot needs --x KEY (an input of the sweep)", key="--x")
    progress = False if args.no_progress else None
    report = run_sweep(
        spec,
        args.out,
        workers=args.workers,
        scheduler=args.scheduler,
        progress=progress,
        retry_failed=args.retry_failed,
    )
    where = f"scheduler {args.scheduler}" if args.scheduler else _n(report.workers, "local worker")
    ran = f"{report.ran} run now on {where}" if report.ran else "none to run"
    print(
        f"{spec.name}: {_n(report.points, 'point')}, {ran}, {report.skipped} already done, "
        f"{report.failed} failed; {report.wall_s:.1f} s; wrote {report.results}"
    )
    for text, count in report.errors[:5]:
        print(f"  failed ({_n(count, 'point')}): {text}")
    if len(report.errors) > 5:
        print(f"  ... {len(report.errors) - 5} other errors: see the error column of {report.results}")
    if args.plot:
        print(f"  plot {_plot(Path(args.out), args.plot, args.x, args.y, None)}")
    return 1 if report.points and report.failed == report.points else 0


def _cmd_plot_sweep(args: argparse.Namespace) -> int:
    directory = Path(args.dir)
    if directory.is_file():
        directory = directory.parent
    if not (directory / RESULTS_FILE).is_file():
        raise ConfigError(f"{directory}: no {RESULTS_FILE} (run sea-hri sweep ... --out {directory} first)", key="DIR")
    print(_plot(directory, args.figure, args.x, args.y, args.out))
    return 0


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``sweep`` and ``plot-sweep`` subcommands to an argparse ``subparsers`` object."""
    p = subparsers.add_parser(
        "sweep",
        help="run a family of scenario runs on Dask; write DIR/results.parquet (resumable)",
        description="Run every point of a sweep file (a base scenario, axes, samples, overrides by dotted key), "
        "one Dask task each, into DIR/results.parquet; finished points are not run again.",
        epilog=_EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("sweep", metavar="SWEEP", help="sweep .toml file (see docs/sweeps.md)")
    p.add_argument("--out", metavar="DIR", required=True, help="output directory (results.parquet, sweep.toml)")
    group = p.add_mutually_exclusive_group()
    group.add_argument("--workers", metavar="N", type=_positive_int, help="local worker processes (default: cores)")
    group.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler, e.g. tcp://HOST:8786")
    p.add_argument("--retry-failed", action="store_true", help="run the points recorded as failed again")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (none anyway when not a tty)")
    p.add_argument("--plot", metavar="FIGURE", action="append", help="after the sweep, plot FIGURE (repeatable)")
    p.add_argument("--x", metavar="KEY", help="with --plot: the input on the x axis")
    p.add_argument("--y", metavar="KEY", help="with --plot: a second input: heatmaps")
    p.set_defaults(func=_cmd_sweep)

    q = subparsers.add_parser(
        "plot-sweep",
        help="plot figures of a sweep over one input (lines) or two (heatmaps)",
        description="Draw figure columns of DIR/results.parquet over one input (lines, one per combination of "
        "the other inputs) or two (heatmaps, one panel per combination of the others) into a PNG.",
        epilog=_EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    q.add_argument("dir", metavar="DIR", help="the sweep's output directory (or its results.parquet)")
    q.add_argument("--figure", metavar="FIGURE", action="append", required=True, help="figure column (repeatable)")
    q.add_argument("--x", metavar="KEY", required=True, help="the input on the x axis")
    q.add_argument("--y", metavar="KEY", help="a second input: heatmaps")
    q.add_argument("--out", metavar="PNG", help="the PNG (default: in DIR, named after the figures and inputs)")
    q.set_defaults(func=_cmd_plot_sweep)
