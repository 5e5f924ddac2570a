"""The ``tune`` subcommand: gains designed for a robot, its SEAs and the control rate.

``sea-hri tune ROBOT [--sea FILE] [--rate HZ] [--lock JOINT ...] [--q0 RAD ...] [--latency CYCLES]
[--link-velocity measured|observer] [--stiffness-tolerance FRACTION] [--out FILE]`` runs
:func:`sea_hri.control.tuning.design_gains` and writes a ``[controller.gains]`` TOML table (to ``--out``, else
to standard output) that meets (34)/(62) with the margin :data:`~sea_hri.control.tuning.CONDITION_MARGIN`,
whose sampled closed loop, without command latency and with ``--latency`` periods of it (default
:data:`~sea_hri.control.tuning.LATENCY_CYCLES`), has no mode with a damping ratio below
:data:`~sea_hri.control.tuning.DAMPING_RATIO_MIN`, and whose rms per-step torque change from the
sensor noise stays below :data:`~sea_hri.control.tuning.NOISE_STEP_MAX_NM`; it prints the conditions,
the noise figure, the least-damped and the slowest modes to standard error. Exit 1 if no gains of the
search reach the damping bound (the best found are still written); the noise bound is reported, met or
NOT MET (on stiff SEAs (62) needs a ``β K_θ`` that carries the ``q`` noise above it: docs/tuning.md).
``--stiffness-tolerance δ`` designs for a spring stiffness known only within ``±δ`` (the bounds then hold on
the plants of stiffness ``K/(1 ± δ)`` too).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..control.gains import Gains
from ..control.tuning import (
    BETA_DT_MAX,
    CONDITION_MARGIN,
    DAMPING_RATIO_MIN,
    LATENCY_CYCLES,
    MOTOR_RATE_DT_MAX,
    NOISE_STEP_MAX_NM,
    TuningResult,
    check_stiffness_tolerance,
    design_gains,
)
from ..core.errors import ConfigError
from ..model.loading import load_robot
from ..scenario.schema import GAIN_KEYS


def _value(v: float | tuple[float, ...]) -> str:
    if isinstance(v, tuple):
        return "[" + ", ".join(f"{x:.6g}" for x in v) + "]"
    return f"{v:.6g}"


def gains_toml(gains: Gains, header: str = "") -> str:
    """A ``[controller.gains]`` table of ``gains`` (scenario keys, units in the names)."""
    lines = [f"# {line}" for line in header.splitlines()]
    lines.append("[controller.gains]")
    for key, fld in GAIN_KEYS.items():
        lines.append(f"{key} = {_value(getattr(gains, fld))}")
    return "\n".join(lines) + "\n"


def describe(result: TuningResult) -> str:
    """The lines ``tune`` prints: conditions, damping bound, noise figure and caps, least-damped and slowest modes."""
    noise_ok = "met" if result.noise_step_Nm <= result.noise_step_max_Nm else "NOT MET"
    L = result.latency_cycles
    loops = f"no latency and {L} period(s) of it" if L else "no command latency"
    with_latency = " with the latency" if L else ""
    tol = result.stiffness_tolerance
    plants = f", stiffness K and K/(1 +- {tol:g})" if tol > 0.0 else ""
    out = [
        f"(34)/(62) with margin {result.margin:g} (lhs >= {result.margin:g} rhs"
        + (f", stiffness K/(1 - {tol:g})" if tol > 0.0 else "")
        + "): "
        + ", ".join(f"{c.name} ratio {c.ratio:.3g}" for c in result.report.conditions if c.required),
        f"damping bound {result.damping_ratio_min:g} ({loops}{plants}): "
        f"{'met' if result.least_damped.damping_ratio >= result.damping_ratio_min else 'NOT MET'} "
        f"over {len(result.configurations)} configurations, {result.evaluated} candidates",
        f"noise: rms per-step |dtau| {result.noise_step_Nm:.3g} N*m from the sensor noise{with_latency} "
        f"(bound {result.noise_step_max_Nm:g}: {noise_ok}); "
        f"beta*T {result.bandwidths_rad_s[1] * result.period_s:.3g} (cap {result.rate_caps[0]:g}), "
        f"K_theta/B*T {result.bandwidths_rad_s[0] * result.period_s:.3g} (cap {result.rate_caps[1]:g})",
        f"least-damped mode: {result.least_damped}",
        f"slowest mode:      {result.slowest}",
    ]
    return "\n".join(out)


def _cmd_tune(args: argparse.Namespace) -> int:
    if not args.rate > 0:
        raise ConfigError(f"--rate must be > 0 Hz, got {args.rate}", key="--rate")
    if args.latency < 0:
        raise ConfigError(f"--latency must be >= 0 control periods, got {args.latency}", key="--latency")
    check_stiffness_tolerance(args.stiffness_tolerance, "--stiffness-tolerance")
    robot = load_robot(args.robot, sea_file=args.sea, locked_joints=args.lock or None, q0=args.q0)
    changes = {"link_velocity": args.link_velocity}
    # at q0 and 5 configurations spread around it
    result = design_gains(
        robot,
        1.0 / args.rate,
        latency_cycles=args.latency,
        config_changes=changes,
        stiffness_tolerance=args.stiffness_tolerance,
    )
    command = f"sea-hri tune {args.robot}" + (f" --sea {args.sea}" if args.sea else "") + f" --rate {args.rate:g}"
    command += f" --latency {args.latency} --link-velocity {args.link_velocity}"
    command += f" --stiffness-tolerance {args.stiffness_tolerance:g}" if args.stiffness_tolerance else ""
    command += "".join(f" --lock {j}" for j in args.lock or ())
    command += (" --q0 " + " ".join(f"{x:g}" for x in args.q0)) if args.q0 else ""
    header = f"{command}\n{describe(result)}"
    text = gains_toml(result.gains, header)
    print(describe(result), file=sys.stderr, flush=True)
    if args.out:
        Path(args.out).write_text(text)
        print(f"wrote {args.out}", file=sys.stderr)
    else:
        print(text, end="")
    return 0 if result.ok else 1


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> argparse.ArgumentParser:
    """Add the ``tune`` subcommand to an argparse ``subparsers`` object; returns its parser."""
    p = subparsers.add_parser(
        "tune",
        help="design gains for a robot, its SEAs and the control rate; write [controller.gains]",
        description="Design the controller gains for a robot, its SEA values and the control rate, and write them "
        "as a [controller.gains] TOML table (to --out, else to standard output) for a scenario to include. "
        f"The gains meet the stability conditions (34)/(62) with a margin of {CONDITION_MARGIN:g}, and the "
        "closed loop (elastic plant, controller and observer, linearised at configurations spread over the "
        "workspace, sampled at the control rate, without command latency and with --latency periods of it) has "
        f"no mode with a damping ratio below {DAMPING_RATIO_MIN:g}; the search keeps beta*T <= {BETA_DT_MAX:g} and "
        f"K_theta/B*T <= {MOTOR_RATE_DT_MAX:g} and prefers gains whose rms per-step torque change from the sensor "
        f"noise is below {NOISE_STEP_MAX_NM:g} N*m. The conditions, the noise figure and the least-damped and "
        "slowest modes are printed to standard error; see docs/tuning.md. "
        "Exit 1 if no gains of the search reach the damping bound (the best found are still written); the noise "
        "bound is reported, met or NOT MET.",
    )
    p.add_argument("robot", metavar="ROBOT", help="shipped name, example-robot-data name, URDF or robot .toml path")
    p.add_argument("--sea", metavar="FILE", default=None, help="SEA sidecar TOML ([defaults], [joints.NAME])")
    p.add_argument("--rate", metavar="HZ", type=float, default=1000.0, help="control rate [Hz] (default 1000)")
    p.add_argument("--lock", metavar="JOINT", action="append", help="lock a joint at q0 (repeatable; e.g. a gripper)")
    p.add_argument(
        "--q0",
        metavar="RAD",
        type=float,
        nargs="+",
        default=None,
        help="configuration to design around [rad] (default: the robot's q0; zeros may be a singular pose)",
    )
    p.add_argument(
        "--latency",
        metavar="CYCLES",
        type=int,
        default=LATENCY_CYCLES,
        help=f"command latency of the drive [control periods] checked besides none (default {LATENCY_CYCLES})",
    )
    p.add_argument(
        "--link-velocity",
        choices=("measured", "observer"),
        default="measured",
        help="the q' the law will get: measured, or the link velocity observer (a differentiated potentiometer)",
    )
    p.add_argument(
        "--stiffness-tolerance",
        metavar="FRACTION",
        type=float,
        default=0.0,
        help="the fraction by which the SEA stiffness K may be off (e.g. 0.2): every bound is then also checked on "
        "the plants of stiffness K/(1 +- FRACTION), the conditions on the stiffest (default 0: K exact)",
    )
    p.add_argument("--out", metavar="FILE", default=None, help="write the table here (default: standard output)")
    p.set_defaults(func=_cmd_tune)
    return p
