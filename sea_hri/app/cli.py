"""The ``sea-hri`` command (also ``python -m sea_hri``).

Subcommands: ``run``, ``check-gains``, ``scenarios``, ``robots``, ``show`` and ``drive``
(:mod:`sea_hri.app.drive`). Exit codes (:data:`EXIT_CODES`) are stable for scripts.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import cast

from .. import __version__
from ..control.gains import check_gains
from ..core.errors import ConfigError, GainConditionError, RobotModelError, SeaHriError
from ..model.loading import list_example_robot_data, list_shipped_robots, load_robot
from ..scenario import (
    build,
    build_gains,
    build_robot,
    list_shipped_scenarios,
    load_scenario,
    shipped_scenarios_dir,
)
from . import drive, replay
from .run import default_out_dir, run_scenario
from .summary import format_summary, json_safe

EXIT_OK = 0
EXIT_FAILED = 1  # the run diverged, or the gains violate (34)/(62)
EXIT_USAGE = 2  # bad command line or configuration (the message names the key)
EXIT_RUNTIME = 3  # anything else failed at run time (viewer, file system, numerical error)
EXIT_INTERRUPTED = 130

#: Exit codes and their meaning.
EXIT_CODES = {
    EXIT_OK: "success",
    EXIT_FAILED: "the run diverged, or the gains violate the stability conditions (34)/(62)",
    EXIT_USAGE: "usage or configuration error (the message names the key or file)",
    EXIT_RUNTIME: "runtime failure (viewer, file system, unexpected numerical error)",
    EXIT_INTERRUPTED: "interrupted (Ctrl-C)",
}

_EPILOG = """\
examples:
  sea-hri run scenarios/paper_fig6.toml --out runs/paper_fig6      # section V-A, headless
  sea-hri run scenarios/paper_fig6.toml --plot                      # + Fig. 6 style PNGs
  sea-hri run paper_fig9 --duration 8 --plot                        # a shipped scenario, by name
  sea-hri run scenarios/panda_obstacle.toml --view                  # live meshcat viewer (URL printed)
  sea-hri run scenarios/ur5_obstacle.toml --html runs/ur5.html      # offline HTML replay
  sea-hri check-gains scenarios/paper_fig7_very_small.toml          # conditions (34), (39), (62)
  sea-hri scenarios                                                 # what is shipped
  sea-hri robots                                                    # what can be loaded
  sea-hri show panda --seconds 10                                   # the robot in the viewer

exit codes:
"""


class _Parser(argparse.ArgumentParser):
    """argparse with exit code 2 and a one-line hint on usage errors."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.print_usage(sys.stderr)
        self.exit(EXIT_USAGE, f"sea-hri: error: {message}\n(see sea-hri --help)\n")


def _err(message: str) -> None:
    print(f"sea-hri: error: {message}", file=sys.stderr, flush=True)


# ---------------------------------------------------------------------------------------------
# run
# ---------------------------------------------------------------------------------------------
def _cmd_run(args: argparse.Namespace) -> int:
    scenario = load_scenario(args.scenario)
    if args.duration is not None:
        if not args.duration > 0:
            raise ConfigError(f"--duration must be > 0 s, got {args.duration}", key="--duration")
        scenario = scenario.with_duration(args.duration)
    out = Path(args.out) if args.out else default_out_dir(scenario)
    setup = build(scenario)
    viewer = None
    callback = None
    if args.view:
        from ..viz import LiveView, open_viewer  # here, not at the top: meshcat adds ~1.2 s to every command

        viewer = open_viewer(setup.robot, open_browser=False)
        if scenario.obstacles:
            viewer.draw_obstacles(scenario.obstacles)
        callback = LiveView(viewer)
    progress = None if not args.no_progress else False
    try:
        result = run_scenario(scenario, out, plot=args.plot, progress=progress, callback=callback, setup=setup)
        if args.html:
            from ..viz import export_html  # here, not at the top: meshcat adds ~1.2 s to every command

            result.files["html"] = export_html(setup.robot, result.log, args.html, obstacles=scenario.obstacles)
        if viewer is not None:
            if callback is not None and hasattr(callback, "flush"):
                callback.flush()
            if sys.stdin.isatty() and sys.stdout.isatty():
                print(
                    f"{format_summary(result.summary)}\nthe viewer stays open at {viewer.url}; Ctrl-C to quit",
                    flush=True,
                )
                try:
                    while True:
                        time.sleep(0.5)
                except KeyboardInterrupt:
                    pass
    finally:
        if viewer is not None:
            viewer.close()
    summary = result.summary
    if args.json:
        print(json.dumps(json_safe(summary), indent=2))
    elif not args.quiet:
        print(format_summary(summary))
        written = ", ".join(p.name for key, p in result.files.items() if isinstance(p, Path) and key != "html")
        plots = result.plots
        print(
            f"  wrote {out}/: {written}"
            + (f", {', '.join(p.name for p in plots)}" if plots else "")
            + (f"; html {result.files['html']}" if "html" in result.files else "")
        )
    return EXIT_FAILED if result.diverged else EXIT_OK


# ---------------------------------------------------------------------------------------------
# check-gains
# ---------------------------------------------------------------------------------------------
def _cmd_check_gains(args: argparse.Namespace) -> int:
    scenario = load_scenario(args.scenario)
    robot = build_robot(scenario)
    gains = build_gains(scenario, robot)
    cfg = dict(scenario.controller.config)
    bound = cfg.get("D_q_lower_bound", tuple(float(v) for v in robot.sea.D_q))
    report = check_gains(gains, robot.sea.K, bound)
    print(
        f"{scenario.name}: robot {robot.name}, K = {list(map(float, robot.sea.K))} N·m/rad, "
        f"D_q lower bound = {bound} N·m·s/rad, controller {scenario.controller.kind}"
    )
    if scenario.controller.kind not in ("proposed", "printed"):
        print("  (the conditions are those of the proposed controller; the baselines do not use them all)")
    for c in report.conditions:
        print(f"  {c}")
    print(f"  lambda_min P(33) = {report.lambda_min_P33:.6g}, P(61) = {report.lambda_min_P61:.6g} (w = 0)")
    print(
        "  gains OK: required conditions (34), (62) hold"
        if report.ok
        else f"  gains VIOLATE: {', '.join(c.name for c in report.failed)}"
    )
    return EXIT_OK if report.ok else EXIT_FAILED


# ---------------------------------------------------------------------------------------------
# listings and viewer
# ---------------------------------------------------------------------------------------------
def _cmd_scenarios(args: argparse.Namespace) -> int:
    directory = shipped_scenarios_dir()
    print(f"shipped scenarios ({directory}):")
    for name in list_shipped_scenarios():
        try:
            description = load_scenario(name).description
        except ConfigError as exc:  # pragma: no cover - shipped files are tested
            description = f"INVALID: {exc}"
        print(f"  {name:28s} {description}")
    return EXIT_OK


def _cmd_robots(args: argparse.Namespace) -> int:
    print("shipped robots (SEA parameters included; load by name):")
    for name in list_shipped_robots():
        print(f"  {name}")
    names = list_example_robot_data()
    print(
        f"example-robot-data names ({len(names)}; give SEA parameters in [robot.sea] of a scenario "
        "or a sidecar; not all are fixed-base arms):"
    )
    line = "  "
    for name in names:
        if len(line) + len(name) > 98:
            print(line.rstrip())
            line = "  "
        line += name + " "
    if line.strip():
        print(line.rstrip())
    print("or a URDF path (SEA parameters in <transmission><sea .../> or a NAME.sea.toml sidecar)")
    return EXIT_OK


def _cmd_show(args: argparse.Namespace) -> int:
    from ..viz import open_viewer  # here, not at the top: meshcat adds ~1.2 s to every command

    try:
        robot = load_robot(args.robot)
    except RobotModelError as exc:
        raise ConfigError(f"ROBOT {args.robot!r}: {exc}", key="ROBOT") from exc
    viewer = open_viewer(robot, open_browser=args.browser, port=args.port)
    try:
        viewer.display(robot.q0)
        if args.seconds is None:
            print("showing the robot at q0; Ctrl-C to quit", flush=True)
            while True:
                time.sleep(0.5)
        else:
            time.sleep(args.seconds)
    finally:
        viewer.close()
    return EXIT_OK


# ---------------------------------------------------------------------------------------------
# parser and main
# ---------------------------------------------------------------------------------------------
def _non_negative(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not value >= 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text}")
    return value


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (subcommands registered)."""
    parser = _Parser(
        prog="sea-hri",
        description="Adaptive human-robot interaction control for robots driven by series elastic actuators "
        "(Li, Pan, Chen, Yu, T-RO 2017): run scenarios, check gains, view robots.",
        epilog=_EPILOG + "\n".join(f"  {code:<4} {meaning}" for code, meaning in EXIT_CODES.items()),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"sea-hri {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    run = sub.add_parser(
        "run",
        help="simulate a scenario; write log.npz, summary.json (and plots)",
        description="Simulate a scenario file (or a shipped scenario by name) and write its log and summary.",
        epilog=_EPILOG + "\n".join(f"  {code:<4} {meaning}" for code, meaning in EXIT_CODES.items()),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    run.add_argument("scenario", metavar="SCENARIO", help="scenario .toml file, or the name of a shipped scenario")
    run.add_argument("--out", metavar="DIR", help="output directory (default: runs/<scenario name>)")
    run.add_argument("--plot", action="store_true", help="also write PNG figures like the paper's")
    run.add_argument("--view", action="store_true", help="show the run live in a meshcat viewer (URL printed)")
    run.add_argument("--html", metavar="FILE", help="write a self-contained HTML replay of the run")
    run.add_argument("--duration", metavar="S", type=float, help="override simulation.duration_s [s]")
    run.add_argument("--no-progress", action="store_true", help="no progress bar (none anyway when not a tty)")
    run.add_argument("--json", action="store_true", help="print the whole summary as JSON")
    run.add_argument("--quiet", "-q", action="store_true", help="print nothing on success")
    run.set_defaults(func=_cmd_run)

    check = sub.add_parser(
        "check-gains",
        help="print the gain conditions (34), (39), (62) with margins",
        description="Evaluate the stability conditions of the scenario's gains at w = 0, with "
        "the robot's K and the link friction lower bound (controller.config."
        "D_q_lower_bound, default the robot's D_q). Exit 1 if (34)/(62) fail.",
    )
    check.add_argument("scenario", metavar="SCENARIO")
    check.set_defaults(func=_cmd_check_gains)

    scen = sub.add_parser("scenarios", help="list the shipped scenarios")
    scen.set_defaults(func=_cmd_scenarios)

    robots = sub.add_parser("robots", help="list the robots that can be loaded")
    robots.set_defaults(func=_cmd_robots)

    show = sub.add_parser(
        "show",
        help="open a robot in the meshcat viewer (loopback; prints the URL)",
        description="Serve the robot at its q0 on http://127.0.0.1:<port>/static/ until Ctrl-C (or --seconds).",
    )
    show.add_argument("robot", metavar="ROBOT", help="shipped name, example-robot-data name or URDF path")
    show.add_argument("--seconds", metavar="S", type=_non_negative, help="exit after S seconds (scripts, tests)")
    show.add_argument("--port", type=int, default=None, help="server port (default: the viewer's)")
    show.add_argument("--browser", action="store_true", help="also open a browser tab")
    show.set_defaults(func=_cmd_show)

    # the subparsers make _Parser objects, which are ArgumentParsers (the type parameter is invariant)
    drive.register(cast("argparse._SubParsersAction[argparse.ArgumentParser]", sub))
    replay.register(cast("argparse._SubParsersAction[argparse.ArgumentParser]", sub))
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``sea-hri``; returns the exit code (see :data:`EXIT_CODES`)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, usage errors
        return int(exc.code) if isinstance(exc.code, int) else EXIT_USAGE
    if getattr(args, "func", None) is None:
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    try:
        return int(args.func(args))
    except GainConditionError as exc:
        _err(f"gains violate the stability conditions: {exc}")
        return EXIT_FAILED
    except (ConfigError, RobotModelError) as exc:
        _err(str(exc))
        return EXIT_USAGE
    except KeyboardInterrupt:
        _err("interrupted")
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # stdout closed early (e.g. piped into head): the work is done
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    except SeaHriError as exc:
        _err(f"{type(exc).__name__}: {exc}")
        return EXIT_RUNTIME
    except (OSError, RuntimeError, ValueError, FloatingPointError, ArithmeticError) as exc:
        _err(f"runtime failure: {type(exc).__name__}: {exc}")
        return EXIT_RUNTIME


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
