"""Robustness matrix of the HRI controller: wrong estimates, plant damping, stiffness error, sensor effects.

Run: ``python benchmarks/robustness.py [--robot two_link|panda|all] [--workers N] [--quick] [--no-sensors]
[--gains paper|tuned] [--set-gain NAME=VALUE ...] [--set-engagement NAME=VALUE ...] [--duration S] [--true-model]
[--only-effect latency|noise|quantise|difference] [--json PATH]``, or
``python benchmarks/robustness.py --counts-from PATH``, or ``python benchmarks/robustness.py --floor``.

Runs the cases of :func:`sea_hri.app.robustness.two_link_matrix` (144 two-link cases, ~7-15 s each) and
:func:`~sea_hri.app.robustness.panda_matrix` (4 Panda cases) in a process pool, and prints one row per
case with every figure (violations of the issue's limits marked ``*``), the worst case per figure and the
total wall time. ``--quick`` runs only the corners (:func:`~sea_hri.app.robustness.two_link_corners`: 9
two-link cases; the Panda's ψ_q 0.5 / 1.5 with ψ_θ = 0). ``--no-sensors`` runs the same cases with
:meth:`SensorEffects.off() <sea_hri.app.robustness.SensorEffects.off>` (the controller sees the plant's state).
``--gains tuned`` replaces the default gains (the paper's V-A gains on the two-link arm, ``panda_gains`` on the
Panda) by those :func:`sea_hri.app.robustness.case_gains` designs for each case: ``sea-hri tune``'s design
for what that case's controller knows (its spring stiffness, the plant's ``D_q`` as the lower bound, the
measurement path), at the matrix's start configuration, with one period of latency in the checked loop and the
stiffness known within ``--stiffness-tolerance`` (default 0.2, the matrix's ``K`` error; 0: designed for the
controller's ``K`` as if it were exact).
``--set-gain K_q=8`` changes one gain of the two-link
arm's (``Gains`` field name and value, repeatable; e.g. the paper's V-A gains with ``K_q = 8`` instead of 20,
which damps their 16 Hz mode; see ``docs/robustness.md``). ``--set-engagement omega_capture_rad_s=5`` changes one
field of the controller's :class:`~sea_hri.control.engagement.EngagementConfig` in every case (repeatable).
``--duration S`` runs every case for ``S`` simulated seconds instead of the robot's default (two-link 18 s, Panda
8 s): the Panda's circle reaches the configuration where its gains burst only after 18 s (``docs/robustness.md``).
``--only-effect E`` turns on one sensor effect alone (``latency``: one period of command latency; ``noise``: the
reading noise of :class:`~sea_hri.app.robustness.SensorEffects`; ``quantise``: the calibration's sensor chain;
``difference``: ``q'`` from the filtered difference of ``q``), to see which one a gain set cannot take.
``--true-model`` adds the Panda's true-model case (``ψ^_q = ψ_q``, ``ψ^_θ = D_θ``; the two-link matrix has its own).
``--counts-from PATH`` runs nothing: it reads a file
written by ``--json`` and prints how many two-link cases meet every limit (per stiffness factor) and how many
miss each one. ``--floor`` runs only the true-model case (``ψ^_q = ψ_q``, ``ψ^_θ = D_θ``, ``D_q = 2.5``, ``K`` × 1)
and prints the torque's per-step ``|Δτ|`` over steady tracking before the push (2-8 s): the floor the sensor
chain alone puts under the release-step limit, with every sensor effect, with the noise off (quantisation and
latency only), and without sensor effects, for the paper's gains and for those of ``--set-gain``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed

import numpy as np

from sea_hri.app.robustness import (
    STIFFNESS_TOLERANCE,
    CaseResult,
    Limits,
    RobustnessCase,
    SensorEffects,
    case_gains,
    format_table,
    missed_counts,
    panda_matrix,
    run_case,
    two_link_corners,
    two_link_matrix,
    violations,
)
from sea_hri.app.tune import describe
from sea_hri.control import Gains
from sea_hri.control.engagement import EngagementConfig
from sea_hri.core.errors import ConfigError


def cases(
    robot: str, quick: bool, sensors: SensorEffects, duration_s: float | None = None, true_model: bool = False
) -> list[RobustnessCase]:
    """The cases to run for ``--robot``, ``--quick``, the sensor effects, ``--duration`` and ``--true-model``."""
    out: list[RobustnessCase] = []
    if robot in ("two_link", "all"):
        out += two_link_corners(sensors) if quick else two_link_matrix(sensors)
    if robot in ("panda", "all"):
        panda = panda_matrix(sensors)
        out += [c for c in panda if c.psi_theta_fraction == 0.0] if quick else panda
        if true_model:
            out.append(RobustnessCase("panda", 1.0, "all", 1.0, None, 1.0, sensors))
    if duration_s is not None:
        out = [dataclasses.replace(c, duration_s=duration_s) for c in out]
    return out


_ON = SensorEffects()
#: ``--only-effect``: the fields that turn one sensor effect of :class:`SensorEffects` on, at its default size.
ONE_EFFECT: dict[str, dict[str, object]] = {
    "latency": {"latency_cycles": _ON.latency_cycles},
    "noise": {k: getattr(_ON, k) for k in ("noise_q_rad", "noise_theta_rad", "noise_tau_o_Nm", "noise_force_N")},
    "quantise": {"quantise": True},
    "difference": {"dq_source": "difference", "velocity_cutoff_hz": _ON.velocity_cutoff_hz},
}

FIGURES = (
    "diverged_at_s",
    "saturated_steps",
    "push_peak_Nm",
    "push_step_Nm",
    "yield_s",
    "release_peak_Nm",
    "release_step_Nm",
    "back_s",
    "max_e_o_rad",
    "final_error_m",
)


def write_json(path: str, results: list[CaseResult]) -> None:
    """``{label: {figure: value}}`` of the two-link cases (the file the matrix test bounds against)."""
    out = {r.case.label: {k: getattr(r, k) for k in FIGURES} for r in results if r.case.robot == "two_link"}
    with open(path, "w", encoding="utf-8") as f:
        json.dump(out, f, indent=1, sort_keys=True, allow_nan=False)
        f.write("\n")


def print_counts(path: str) -> None:
    """The summary of a ``--json`` file: cases meeting every limit (per ``K`` factor) and misses per limit."""
    with open(path, encoding="utf-8") as f:
        data = json.load(f)
    limits = Limits.for_robot("two_link")
    per_case = {label: violations(fig, limits) for label, fig in data.items()}
    ok = [label for label, v in per_case.items() if not v]
    by_k: dict[str, list[int]] = {}
    for label, v in per_case.items():
        k = label.split("K x", 1)[1].split(",", 1)[0]
        by_k.setdefault(k, [0, 0])
        by_k[k][0] += not v
        by_k[k][1] += 1
    print(f"{path}: {len(data)} two-link cases, {len(ok)} meet every limit")
    print("  by the controller's K: " + ", ".join(f"x{k}: {a} of {b}" for k, (a, b) in sorted(by_k.items())))
    print("  cases missing each limit: " + ", ".join(f"{k} {c}" for k, c in missed_counts(per_case.values()).items()))
    steps = sorted(fig["release_step_Nm"] for fig in data.values())
    print(f"  release step: median {steps[len(steps) // 2]:.3g} N·m")
    if len(ok) <= len(data) - len(ok):
        for label in ok:
            print(f"  meets every limit: {label}")
    else:
        for label, v in per_case.items():
            if v:
                print(f"  misses: {label}: " + "; ".join(v))


def _run(case: RobustnessCase, gains: Gains | None, engagement: EngagementConfig | None) -> CaseResult:
    """One case in a worker, without its time series (they are not printed; keeps the results small)."""
    controller = None if engagement is None else {"engagement": engagement}
    return dataclasses.replace(run_case(case, controller=controller, gains=gains), trace=None)


def _changes(items: list[str], cls: type, option: str, parser: argparse.ArgumentParser) -> dict[str, float]:
    """``NAME=VALUE`` items as ``{name: float}``, each name a field of the dataclass ``cls``."""
    fields = {f.name for f in dataclasses.fields(cls)}
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or name not in fields:
            parser.error(f"{option} {item!r}: expected NAME=VALUE with NAME a field of {cls.__name__}")
        out[name] = float(value)
    return out


def print_floor(gains: list[tuple[str, Gains]]) -> None:
    """``--floor``: per-step ``|Δτ|`` [N·m] over 2-8 s of the true-model case, by gains and sensor effects."""
    effects = {
        "sensor effects on": SensorEffects(),
        "noise off": SensorEffects(noise_q_rad=0.0, noise_theta_rad=0.0, noise_tau_o_Nm=0.0, noise_force_N=0.0),
        "sensor effects off": SensorEffects.off(),
    }
    print("true-model case, per-step |Δτ| over steady tracking (2-8 s) [N·m]: max / rms")
    for name, g in gains:
        for label, sensors in effects.items():
            case = RobustnessCase(psi_q_fraction=1.0, psi_theta_fraction=1.0, D_q=2.5, sensors=sensors)
            trace = run_case(case, gains=g).trace
            assert trace is not None
            s = (trace.t[1:] >= 2.0) & (trace.t[1:] < 8.0)
            step = np.abs(np.diff(trace.tau, axis=0))[s]
            print(f"  {name:>24}, {label:>18}: {step.max():.3f} / {np.sqrt(np.mean(step**2)):.3f}", flush=True)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--robot", choices=("two_link", "panda", "all"), default="all")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="processes (default: all CPUs)")
    parser.add_argument("--quick", action="store_true", help="only the corners of the matrix")
    parser.add_argument(
        "--no-sensors", action="store_true", help="SensorEffects.off(): no latency, noise, quantisation"
    )
    parser.add_argument(
        "--gains",
        choices=("paper", "tuned"),
        default="paper",
        help="paper: the V-A gains (Panda: panda_gains); tuned: case_gains of each case",
    )
    parser.add_argument(
        "--stiffness-tolerance",
        type=float,
        default=STIFFNESS_TOLERANCE,
        help=f"with --gains tuned: the fraction of K the design allows for (default {STIFFNESS_TOLERANCE:g})",
    )
    parser.add_argument(
        "--set-gain",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="change one gain of the two-link arm's (a Gains field, e.g. K_q=8); repeatable",
    )
    parser.add_argument(
        "--set-engagement",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="change one field of the controller's EngagementConfig (e.g. omega_capture_rad_s=5); repeatable",
    )
    parser.add_argument(
        "--duration", type=float, metavar="S", help="simulated seconds of every case (default: the robot's)"
    )
    parser.add_argument("--true-model", action="store_true", help="add the Panda's true-model case")
    parser.add_argument(
        "--only-effect", choices=tuple(ONE_EFFECT), help="one sensor effect alone (the others off); see above"
    )
    parser.add_argument("--json", metavar="PATH", help="also write every case's figures, by label, as JSON")
    parser.add_argument("--counts-from", metavar="PATH", help="print the summary of a --json file and exit")
    parser.add_argument(
        "--floor", action="store_true", help="only the per-step torque of steady tracking, true model (see above)"
    )
    args = parser.parse_args(argv)
    if args.counts_from:
        print_counts(args.counts_from)
        return 0
    if args.workers < 1:
        parser.error("--workers must be >= 1")
    sensors = SensorEffects.off() if args.no_sensors else SensorEffects()
    if args.only_effect:
        if args.no_sensors:
            parser.error("--only-effect and --no-sensors exclude each other")
        sensors = dataclasses.replace(SensorEffects.off(), **ONE_EFFECT[args.only_effect])
    try:
        todo = cases(args.robot, args.quick, sensors, args.duration, args.true_model)
    except ConfigError as exc:
        parser.error(str(exc))
    gains: dict[str, Gains] = {}
    per_case: dict[int, Gains] = {}  # --gains tuned: designed for each case
    if args.gains == "tuned":
        if args.set_gain or args.floor:
            parser.error("--gains tuned designs the gains of every case: it takes neither --set-gain nor --floor")
        designed: set[tuple[str, float | None, float]] = set()
        for i, c in enumerate(todo):
            result = case_gains(c, args.stiffness_tolerance)  # cached: one design per (robot, D_q, K)
            per_case[i] = result.gains
            if (c.robot, c.D_q, c.K_factor) not in designed:
                designed.add((c.robot, c.D_q, c.K_factor))
                print(f"{c.robot}, D_q {c.D_q}, K x{c.K_factor:g}: {describe(result)}", flush=True)
                print(f"  {result.gains}", flush=True)
    if args.set_gain:
        changes = _changes(args.set_gain, Gains, "--set-gain", parser)
        gains["two_link"] = dataclasses.replace(Gains(), **changes)
    engagement = None
    if args.set_engagement:
        engagement = EngagementConfig(**_changes(args.set_engagement, EngagementConfig, "--set-engagement", parser))
    for r, g in gains.items():
        print(f"{r}: gains {g}", flush=True)
    if args.floor:
        variants = [("paper", Gains())]
        if "two_link" in gains:
            variants.append((", ".join(args.set_gain), gains["two_link"]))
        print_floor(variants)
        return 0
    print(
        f"{len(todo)} cases on {args.workers} workers, sensors "
        + (f"{args.only_effect} only" if args.only_effect else "off" if args.no_sensors else "on")
        + ", "
        f"gains {args.gains}" + "".join(f", {item}" for item in args.set_gain + args.set_engagement),
        flush=True,
    )
    start = time.perf_counter()
    results: dict[int, CaseResult] = {}
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        futures = {pool.submit(_run, c, per_case.get(i, gains.get(c.robot)), engagement): i for i, c in enumerate(todo)}
        for done, fut in enumerate(as_completed(futures), 1):
            i = futures[fut]
            results[i] = fut.result()
            r = results[i]
            print(f"  [{done}/{len(todo)}] {r.case.label}: {r.wall_s:.1f} s", file=sys.stderr, flush=True)
    wall = time.perf_counter() - start
    ordered = [results[i] for i in range(len(todo))]
    print(format_table(ordered))
    if args.json:
        write_json(args.json, ordered)
    cpu = sum(r.wall_s for r in ordered)
    print(f"total wall time {wall:.1f} s ({cpu:.1f} s of simulation, {cpu / max(len(ordered), 1):.1f} s per case)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
