"""Where one control step of :class:`sea_hri.control.HRIController` spends its time, stage by stage.

The step is replayed on the measurements of a closed-loop tracking run on the plant (as in
``bench_controller.py``), once plain and once with each stage's method wrapped in a timer:

* kinematics: ``TaskKinematics.update`` (x, J, J');
* intent/weight/trajectory: ``_intent`` (τ_o, f_e, (10)), both ``WeightShaper.update``,
  ``trajectory.evaluate``, ``ReferenceOffset.update`` (capture/return);
* reference and damped J⁺: ``RobotLevel.reference`` ((12) and its exact derivative);
* Slotine–Li: ``RobotLevel.desired_input`` (Y_q of (6), s_q (11), θ_d (15));
* observer/motor level: ``DesiredInputObserver.output``/``advance`` (49)-(50), θ^_d'', motor level
  (51)-(54) (``MotorLevel.torque_stacked``, or ``torque`` in older trees);
* adaptation: ``RobotLevel.adapt`` (filtered regressor (7) every ``composite_every`` steps, (16));
* glue: the rest of ``HRIController.step`` (instrumented total minus the stages).

Beside each stage, the bare Pinocchio calls it makes, timed on the same states
(``bench_controller.bench``'s figures): kinematics 4 calls; Slotine–Li 2-3 regressor calls;
adaptation one ``getJointVelocityDerivatives`` per joint every ``composite_every`` steps.
A timer costs ~0.1 µs per wrapped call; the plain median is printed beside the instrumented one.

Run: ``python benchmarks/bench_attribution.py [--robots panda two_link] [--steps 2000] [--every 4]``.
Medians [µs], best of 5 blocks (the machine may be shared: ``uptime`` is printed).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_controller as bc

from sea_hri import load_robot
from sea_hri.control import ControllerConfig, HRIController
from sea_hri.control.gains import Gains
from sea_hri.control.trajectory import Circle, Sinusoid
from sea_hri.model.kinematics import TaskKinematics
from sea_hri.model.regressor import true_parameters

STAGES = ("kinematics", "intent/weight/trajectory", "reference + damped J+", "Slotine-Li (6),(15)",
          "observer/motor level", "adaptation (7),(16)")


def _setup(name: str, steps: int, every: int):
    robot = load_robot(name)
    m = robot.m
    q0 = robot.q0 if name != "two_link" else np.array([0.776, 1.057])
    x0 = TaskKinematics(robot).position(q0)
    if m >= 2:
        traj = Circle(center=x0 - 0.05 * np.eye(m)[1], radius=0.05, omega=0.5, u=np.eye(m)[0], v=np.eye(m)[1])
    else:
        traj = Sinusoid(x0, 0.1, 1.0)
    gains = Gains() if name == "two_link" else bc.arm_gains(robot, q0)
    cfg = ControllerConfig(gains=gains, D_q_lower_bound=2.5 if name == "two_link" else 1.0,
                           validate_measurements=False, composite_every=every)
    meas = bc.closed_loop_stream(robot, traj, cfg, q0, steps)
    ctl = HRIController(robot, traj, cfg, psi_q0=true_parameters(robot))
    return ctl, meas


def _instrument(ctl: HRIController) -> dict[str, list[int]]:
    """Wrap each stage's methods on the instances; returns stage -> per-step accumulated ns."""
    acc: dict[str, int] = defaultdict(int)

    def wrap(obj: object, attr: str, stage: str) -> None:
        if not hasattr(obj, attr):  # a method of another version of the code
            return
        fn: Callable = getattr(obj, attr)
        clock = time.perf_counter_ns

        def timed(*args, **kwargs):
            t0 = clock()
            out = fn(*args, **kwargs)
            acc[stage] += clock() - t0
            return out

        setattr(obj, attr, timed)

    rl = ctl.robot_level
    wrap(ctl.kin, "update", STAGES[0])
    for obj, attr in ((ctl, "_intent"), (ctl.shaper, "update"), (ctl.shaper_ref, "update"),
                      (ctl.trajectory, "evaluate"), (ctl.offset, "update")):
        wrap(obj, attr, STAGES[1])
    wrap(rl, "reference", STAGES[2])
    wrap(rl, "desired_input", STAGES[3])
    for obj, attr in ((ctl.observer, "output"), (ctl.ddtheta, "update"), (ctl.motor, "torque"),
                      (ctl.motor, "torque_stacked"), (ctl.motor, "adapt"), (ctl.observer, "advance")):
        wrap(obj, attr, STAGES[4])
    wrap(rl, "adapt", STAGES[5])
    return acc  # type: ignore[return-value]


def attribute(name: str, steps: int, every: int) -> None:
    ctl, meas = _setup(name, steps, every)

    def one(i: int) -> None:
        if i == 0:
            ctl.reset(meas[0])
        ctl.step(meas[i])

    plain = float(np.median(bc._timeit(one, steps)))
    acc = _instrument(ctl)
    best: dict[str, float] | None = None
    for _ in range(5):
        per_step: dict[str, list[float]] = {s: [] for s in (*STAGES, "total")}
        ctl.reset(meas[0])
        for mm in meas[1:]:
            acc.clear()
            t0 = time.perf_counter_ns()
            ctl.step(mm)
            total = time.perf_counter_ns() - t0
            per_step["total"].append(total)
            for s in STAGES:
                per_step[s].append(acc.get(s, 0))
        med = {s: float(np.median(v)) / 1e3 for s, v in per_step.items()}
        # stage means (a stage that runs every k-th step has a median that hides it)
        mean = {s: float(np.mean(v)) / 1e3 for s, v in per_step.items()}
        block = {**{f"med:{s}": v for s, v in med.items()}, **{f"mean:{s}": v for s, v in mean.items()}}
        if best is None or block["med:total"] < best["med:total"]:
            best = block
    assert best is not None
    raw = bc.bench(name, steps, every)
    pin_of = {STAGES[0]: raw["kin_raw"], STAGES[3]: (raw["raw3"] + (every - 1) * raw["raw2"]) / every,
              STAGES[5]: raw["raw_mr"] / every}
    print(f"\n{name} (n = {ctl.n}, p = {ctl.regressors.p}, composite_every = {every}): plain step median "
          f"{plain:.1f} µs, instrumented {best['med:total']:.1f} µs (mean {best['mean:total']:.1f})")
    print(f"  {'stage':28s} {'mean':>7s} {'share':>6s} {'Pinocchio':>9s}")
    glue = best["mean:total"] - sum(best[f"mean:{s}"] for s in STAGES)
    for s in STAGES:
        pin_s = pin_of.get(s)
        print(f"  {s:28s} {best[f'mean:{s}']:7.1f} {100 * best[f'mean:{s}'] / best['mean:total']:5.0f}% "
              f"{'' if pin_s is None else f'{pin_s:9.1f}'}")
    print(f"  {'glue (step body)':28s} {glue:7.1f} {100 * glue / best['mean:total']:5.0f}%")
    print(f"  Pinocchio calls in all: {raw['pin_raw']:.1f} µs; plain step / Pinocchio = {plain / raw['pin_raw']:.2f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", nargs="+", default=["panda", "two_link"])
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--every", type=int, default=1, help="composite_every (the shipped scenarios: 1)")
    args = parser.parse_args()
    print(f"load: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores (1-min average)")
    for name in args.robots:
        attribute(name, args.steps, args.every)


if __name__ == "__main__":
    main()
