"""Cost of one full control step of :class:`sea_hri.control.HRIController`, beside its Pinocchio calls.

One step = task kinematics, intent and weight, engagement, robot level with the composite
update (Slotine–Li regressor, filtered regressor), observer, motor level, saturation.
The Pinocchio calls the step makes are timed in the same run, on the same states:

* kinematics: ``computeJointJacobiansTimeVariation`` + ``updateFramePlacement`` +
  ``getFrameJacobian`` + ``getFrameJacobianTimeVariation`` (``TaskKinematics.update``);
* Slotine–Li regressor: three ``computeJointTorqueRegressor`` (``Regressors.slotine_li``);
* filtered regressor: ``Regressors.momentum_and_rest`` (two ``computeJointTorqueRegressor``,
  ``computeForwardKinematicsDerivatives``, one ``getJointVelocityDerivatives`` per joint) —
  the regressor module's own numpy work is inside this figure.

Run: ``python benchmarks/bench_controller.py [--steps 3000] [--robots two_link ur5 panda]``.
Prints median, mean and 90th percentile [µs] (best of 5 blocks: the machine is shared) and the
ratios step / (sea_hri kinematics + regressor calls) and step / (bare Pinocchio calls).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pinocchio as pin

from sea_hri import Measurement, load_robot
from sea_hri.control import ControllerConfig, Gains, HRIController
from sea_hri.kinematics import TaskKinematics
from sea_hri.regressor import Regressors, true_parameters
from sea_hri.trajectory import Circle, Sinusoid

#: Gains meeting (34)/(62) for K = 2000 N·m/rad, D_q >= 1 (ur5, panda benchmark SEAs).
STIFF_GAINS = Gains(alpha_q=4.0, K_q=20.0, alpha_theta=100.0, K_theta=200.0, beta=300.0, K_e=20000.0,
                    R=5.0)


def _timeit(fn, reps: int, blocks: int = 5) -> np.ndarray:
    """Per-call times [µs] of the block (of ``blocks`` runs over ``reps`` calls) with the lowest
    median: the machine is shared, the best block is the least disturbed one."""
    best = None
    for _ in range(blocks):
        out = np.empty(reps)
        for i in range(reps):
            t0 = time.perf_counter_ns()
            fn(i)
            out[i] = time.perf_counter_ns() - t0
        if best is None or np.median(out) < np.median(best):
            best = out
    return best / 1e3  # µs


def bench(name: str, steps: int, composite_every: int = 1) -> dict[str, float]:
    robot = load_robot(name)
    n, m = robot.n, robot.m
    kin = TaskKinematics(robot)
    q0 = robot.q0 if name != "two_link" else np.array([0.776, 1.057])
    x0 = kin.position(q0)
    if m >= 2:
        traj = Circle(center=x0 - 0.05 * np.eye(m)[1], radius=0.05, omega=0.5, u=np.eye(m)[0], v=np.eye(m)[1])
    else:
        traj = Sinusoid(x0, 0.1, 1.0)
    gains = Gains() if name == "two_link" else STIFF_GAINS
    dq_lb = 2.5 if name == "two_link" else 1.0
    cfg = ControllerConfig(gains=gains, D_q_lower_bound=dq_lb, validate_measurements=False,
                           composite_every=composite_every)
    ctl = HRIController(robot, traj, cfg, psi_q0=true_parameters(robot))
    rng = np.random.default_rng(0)
    # a stream of nearby states (a slow motion with small random velocities)
    qs = q0 + 0.05 * np.sin(np.linspace(0, 3, steps))[:, None] * rng.uniform(-1, 1, n)
    dqs = 0.2 * rng.standard_normal((steps, n))
    ths = qs + robot.gravity(q0) / robot.sea.K
    meas = [Measurement(t=1e-3 * k, q=qs[k], dq=dqs[k], theta=ths[k], dtheta=dqs[k], f_e=np.zeros(m))
            for k in range(steps)]
    def one_step(i):
        if i == 0:  # each block replays the same stream from a reset (not timed)
            ctl.reset(meas[0])
        ctl.step(meas[i])

    t_step = _timeit(one_step, steps)
    # the Pinocchio calls of one step, same states
    kin2 = TaskKinematics(robot)
    reg = Regressors(robot)
    a = rng.standard_normal(n)
    t_kin = _timeit(lambda i: kin2.update(qs[i], dqs[i]), steps)
    t_sl = _timeit(lambda i: reg.slotine_li(qs[i], dqs[i], dqs[i], a), steps)
    t_mr = _timeit(lambda i: reg.momentum_and_rest(qs[i], dqs[i]), steps)
    model, data = robot.model, robot.model.createData()
    t_raw3 = _timeit(lambda i: (pin.computeJointTorqueRegressor(model, data, qs[i], dqs[i], a),
                                pin.computeJointTorqueRegressor(model, data, qs[i], dqs[i], a),
                                pin.computeJointTorqueRegressor(model, data, qs[i], dqs[i], a)), steps)
    kin_raw = _timeit(lambda i: (pin.computeJointJacobiansTimeVariation(model, data, qs[i], dqs[i]),
                                 pin.updateFramePlacement(model, data, kin2.frame_id),
                                 pin.getFrameJacobian(model, data, kin2.frame_id, pin.LOCAL_WORLD_ALIGNED),
                                 pin.getFrameJacobianTimeVariation(model, data, kin2.frame_id,
                                                                   pin.LOCAL_WORLD_ALIGNED)), steps)
    nb = model.njoints

    def raw_mr(i):
        pin.computeJointTorqueRegressor(model, data, qs[i], dqs[i], a)
        pin.computeJointTorqueRegressor(model, data, qs[i], dqs[i], a)
        pin.computeForwardKinematicsDerivatives(model, data, qs[i], dqs[i], a)
        for j in range(1, nb):
            pin.getJointVelocityDerivatives(model, data, j, pin.LOCAL)

    t_raw_mr = _timeit(raw_mr, steps)
    med = {k: float(np.median(v)) for k, v in
           {"step": t_step, "kin": t_kin, "slotine_li": t_sl, "momentum_and_rest": t_mr, "3 raw regressors": t_raw3,
            "kin_raw": kin_raw, "raw_mr": t_raw_mr}.items()}
    med["step_mean"] = float(np.mean(t_step))
    med["pin_raw"] = med["kin_raw"] + med["3 raw regressors"] + (med["raw_mr"] / composite_every)
    med["step_p90"] = float(np.percentile(t_step, 90))
    med["pinocchio"] = med["kin"] + med["slotine_li"] + med["momentum_and_rest"] / composite_every
    med["n"], med["p"] = n, reg.p
    return med


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--robots", nargs="+", default=["two_link", "ur5", "panda"])
    parser.add_argument("--composite-every", type=int, nargs="+", default=[1, 4])
    args = parser.parse_args()
    print("step: one HRIController.step (median, mean, p90). Beside it, same run, same states:\n"
          "  kin/Y_SL/W = sea_hri calls (TaskKinematics.update, Regressors.slotine_li, momentum_and_rest),\n"
          "  raw = the bare Pinocchio calls inside them (W's share divided by composite_every).\n"
          "  ratio_mod = step / (kin + Y_SL + W/every), ratio_raw = step / raw.  [µs]")
    print(f"{'robot':9s} {'every':>5s} {'n':>2s} {'p':>3s} {'step':>6s} {'mean':>6s} {'p90':>6s} {'kin':>5s} {'Y_SL':>5s} "
          f"{'W':>5s} {'raw':>5s} {'ratio_mod':>9s} {'ratio_raw':>9s}")
    for every in args.composite_every:
        for name in args.robots:
            r = bench(name, args.steps, every)
            print(f"{name:9s} {every:5d} {r['n']:2d} {r['p']:3d} {r['step']:6.1f} {r['step_mean']:6.1f} "
                  f"{r['step_p90']:6.1f} {r['kin']:5.1f} {r['slotine_li']:5.1f} {r['momentum_and_rest']:5.1f} "
                  f"{r['pin_raw']:5.1f} {r['step'] / r['pinocchio']:9.2f} {r['step'] / r['pin_raw']:9.2f}")


if __name__ == "__main__":
    main()
