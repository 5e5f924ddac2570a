"""The ``sea-hri`` command (also ``python -m sea_hri``).

Subcommands: ``run``, ``check-gains``, ``scenarios``, ``robots``, ``show``, ``play``
(:mod:`sea_hri.app.play`), ``drive`` (:mod:`sea_hri.app.drive`), ``sweep`` and ``plot-sweep``
(:mod:`sea_hri.app.sweep`). Exit codes (:data:`EXIT_CODES`) are stable for scripts.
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
    initial_configuration,
    list_shipped_scenarios,
    load_scenario,
    shipped_scenarios_dir,
)
from . import drive, play, replay, sweep, tune
from .run import StopOnSigint, default_out_dir, run_scenario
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
  sea-hri play paper_fig6                                           # push the arm yourself (browser)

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
    interactive = sys.stdin.isatty() and sys.stdout.isatty()
    view_only = [f"--{k.replace('_', '-')}" for k in ("port", "browser", "no_wait", "wait", "keep_open", "close")]
    used = [flag for flag in view_only if getattr(args, flag[2:].replace("-", "_")) not in (None, False)]
    if used and not args.view:
        raise ConfigError(f"{', '.join(used)}: needs --view", key=used[0])
    if args.view:
        from ..interaction.obstacles import ClearanceMonitor
        from ..viz import LiveView, open_viewer  # here, not at the top: meshcat adds ~1.2 s to every command

        viewer = open_viewer(setup.robot, open_browser=args.browser, port=args.port)
        monitor = None
        if scenario.obstacles:
            viewer.draw_obstacles(scenario.obstacles)
            monitor = ClearanceMonitor(setup.robot, scenario.obstacles)
        callback = LiveView(viewer, clearance=None if monitor is None else monitor.min_distance)
        if not args.no_wait and (interactive or args.wait):
            viewer.hud("sea-hri: waiting for this page; the run starts now")
            print(f"waiting for a browser at {viewer.url} (--no-wait starts at once)", flush=True)
            viewer.wait_for_browser()
    progress = None if not args.no_progress else False
    try:
        with StopOnSigint() as stop:
            if not args.quiet:
                print(
                    f"sea-hri: running {scenario.name} ({scenario.simulation.duration_s:g} s simulated); "
                    "Ctrl-C stops it and keeps what ran",
                    file=sys.stderr,
                    flush=True,
                )
            result = run_scenario(
                scenario, out, plot=args.plot, progress=progress, callback=callback, setup=setup, stop=stop
            )
        if args.html:
            from ..viz import export_html  # here, not at the top: meshcat adds ~1.2 s to every command

            result.files["html"] = export_html(setup.robot, result.log, args.html, obstacles=scenario.obstacles)
        if viewer is not None:
            ended = "interrupted" if result.interrupted else "finished"
            if callback is not None and hasattr(callback, "finish"):
                callback.finish(f"sea-hri: run {ended} (t = {result.log.t[-1]:.2f} s)" if len(result.log.t) else ended)
            if args.keep_open or (interactive and not args.close and not result.interrupted):
                print(
                    f"{format_summary(result.summary)}\nthe viewer stays open at {viewer.url}; Ctrl-C to quit",
                    flush=True,
                )
                # its own SIGINT handler, as during the run: a process started with SIGINT ignored
                # (nohup, a background job of a script) still ends on Ctrl-C / kill -INT
                with StopOnSigint() as quit_requested:
                    while not quit_requested.requested:
                        time.sleep(0.1)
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
    if result.interrupted:
        _err(
            f"interrupted at t = {result.summary['steps_done'] * scenario.control_dt_s:.3f} s of "
            f"{scenario.simulation.duration_s:g} s; {out}/ has the steps done (summary.json: interrupted)"
        )
        return EXIT_INTERRUPTED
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
    if scenario.controller.kind in ("proposed", "printed") and not args.no_modes:
        from ..control.tuning import DAMPING_RATIO_MIN, closed_loop_modes, sample_configurations

        q0 = initial_configuration(scenario, robot)
        qs = sample_configurations(robot, center=q0)
        modes = closed_loop_modes(robot, gains, scenario.control_dt_s, qs)
        print(
            f"  closed-loop modes (sampled at {scenario.simulation.control_rate_hz:g} Hz, {len(qs)} configurations, "
            f"w = 1, adaptation frozen; bound of sea-hri tune: damping ratio >= {DAMPING_RATIO_MIN:g}):"
        )
        for m in modes[:3]:
            print(f"    least damped: {m}")
        for m in sorted(modes, key=lambda m: -m.time_constant_s)[:2]:
            print(f"    slowest:      {m}")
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
        description="Simulate a scenario file (or a shipped scenario by name) and write its log and summary "
        "to --out. Ctrl-C stops the run and keeps what ran (exit 130).",
        epilog=_EPILOG + "\n".join(f"  {code:<4} {meaning}" for code, meaning in EXIT_CODES.items()),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    run.add_argument("scenario", metavar="SCENARIO", help="scenario .toml file, or the name of a shipped scenario")
    run.add_argument("--out", metavar="DIR", help="output directory (default: runs/<scenario name>)")
    run.add_argument("--plot", action="store_true", help="also write PNG figures like the paper's")
    run.add_argument(
        "--view",
        action="store_true",
        help="show the run live in a browser (loopback URL printed); in a terminal it waits for a browser "
        "first and stays open after the run until Ctrl-C",
    )
    run.add_argument("--port", type=int, default=None, help="viewer web port (default: first free of 7000..7099)")
    run.add_argument("--browser", action="store_true", help="with --view: open a browser tab")
    wait = run.add_mutually_exclusive_group()
    wait.add_argument("--no-wait", action="store_true", help="with --view: start without waiting for a browser")
    wait.add_argument("--wait", action="store_true", help="with --view: wait for a browser even when not in a terminal")
    stay = run.add_mutually_exclusive_group()
    stay.add_argument("--keep-open", action="store_true", help="with --view: keep the viewer open after the run")
    stay.add_argument("--close", action="store_true", help="with --view: close the viewer when the run ends")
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
    check.add_argument("scenario", metavar="SCENARIO", help="scenario .toml file, or the name of a shipped scenario")
    check.add_argument("--no-modes", action="store_true", help="skip the closed-loop modes (the conditions only)")
    check.set_defaults(func=_cmd_check_gains)

    scen = sub.add_parser(
        "scenarios",
        help="list the shipped scenarios",
        description="List the scenarios shipped with sea-hri (run any of them by name: sea-hri run NAME).",
    )
    scen.set_defaults(func=_cmd_scenarios)

    robots = sub.add_parser(
        "robots",
        help="list the robots that can be loaded",
        description="List the shipped robots, the example-robot-data names, and how to load your own URDF.",
    )
    robots.set_defaults(func=_cmd_robots)

    show = sub.add_parser(
        "show",
        help="open a robot in the meshcat viewer (loopback; prints the URL)",
        description="Show a robot at its initial configuration q0 in a browser page served on "
        "http://127.0.0.1:<port>/static/ (this machine only) until Ctrl-C (or --seconds).",
    )
    show.add_argument("robot", metavar="ROBOT", help="shipped name, example-robot-data name or URDF path")
    show.add_argument("--seconds", metavar="S", type=_non_negative, help="exit after S seconds (scripts, tests)")
    show.add_argument("--port", type=int, default=None, help="server port (default: the viewer's)")
    show.add_argument("--browser", action="store_true", help="also open a browser tab")
    show.set_defaults(func=_cmd_show)

    # the subparsers make _Parser objects, which are ArgumentParsers (the type parameter is invariant)
    drive.register(cast("argparse._SubParsersAction[argparse.ArgumentParser]", sub))
    tune.register(cast("argparse._SubParsersAction[argparse.ArgumentParser]", sub))
    sweep.register(cast("argparse._SubParsersAction[argparse.ArgumentParser]", sub))
    replay.register(cast("argparse._SubParsersAction[argparse.ArgumentParser]", sub))
    play.register(cast("argparse._SubParsersAction[argparse.ArgumentParser]", sub))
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
        # the controller's message is for Python users; a scenario sets the key in TOML
        _err(
            str(exc).replace(
                "set allow_unstable_gains=True", "set [controller.config] allow_unstable_gains = true in the scenario"
            )
        )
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
