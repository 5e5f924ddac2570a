"""Cost of one full control step of :class:`sea_hri.control.HRIController`, beside its Pinocchio calls.

One step = task kinematics, intent and weight, engagement, robot level with the composite
update (Slotine–Li regressor, filtered regressor), observer, motor level, saturation.
The step is timed on the measurements of a closed-loop tracking run on the plant (states the
controller really meets), and the Pinocchio calls it makes are timed in the same run, on the same
states:

* kinematics: ``computeJointJacobiansTimeVariation`` + ``updateFramePlacement`` +
  ``getFrameJacobian`` + ``getFrameJacobianTimeVariation`` (``TaskKinematics.update``);
* Slotine–Li regressor (``Regressors.slotine_li``): three ``computeJointTorqueRegressor`` on
  the steps that run the filtered regressor (the gravity regressor ``Y_g`` is kept for it), two
  on the others (``composite_every > 1``);
* filtered regressor, every ``composite_every`` steps: ``Regressors.momentum_and_rest`` with
  ``Y_g`` from the Slotine–Li call and the joint kinematics of ``TaskKinematics.data``, i.e. one
  ``getJointVelocityDerivatives`` per joint — the regressor module's own numpy work is inside
  the ``W`` figure, not inside ``raw``.

Run: ``python benchmarks/bench_controller.py [--steps 3000] [--robots two_link ur5 panda]
[--intents force tau_ext]`` (``tau_ext``: the torque intent from the momentum observer, whose
``Y_p``, ``Y_n`` are those of the filtered regressor when it runs every step).
Prints median, mean and 90th percentile [µs] (best of 5 blocks: the machine is shared), the
share of steps whose torque saturated (the ψ^_q and D^_θ updates are skipped on those steps),
and the ratios step / (sea_hri kinematics + regressor calls) and step / (bare Pinocchio calls).
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
import pinocchio as pin

from sea_hri import ElasticJointPlant, Measurement, NoHuman, PlantConfig, load_robot, simulate
from sea_hri.control import ControllerConfig, Gains, HRIController
from sea_hri.model.kinematics import TaskKinematics
from sea_hri.model.regressor import Regressors, true_parameters
from sea_hri.control.trajectory import Circle, Sinusoid

def arm_gains(robot, q0: np.ndarray) -> Gains:
    """Gains meeting (34)/(62) for K = 2000 N·m/rad, D_q >= 1 (the ur5 and panda SEAs), with
    ``K_q = 25 diag M(q0)`` so that every joint's link loop has a ~25 rad/s bandwidth (as in
    ``tests/test_panda_hri.py``)."""
    M = pin.crba(robot.model, robot.model.createData(), robot.configuration(q0))
    K_q = tuple(float(v) for v in np.round(25.0 * np.diag(M), 3))
    return Gains(alpha_q=4.0, K_q=K_q, alpha_theta=100.0, K_theta=150.0, beta=500.0, K_e=1e4, R=5.0)


def closed_loop_stream(robot, trajectory, config: ControllerConfig, q0: np.ndarray, steps: int,
                       settle_s: float = 0.5) -> list[Measurement]:
    """Measurements of a closed-loop tracking run on the plant (RK4 at the control period), after
    ``settle_s``: states the controller really meets, not random ones that saturate it."""
    plant = ElasticJointPlant(robot, PlantConfig(control_dt_s=1e-3, dt_s=1e-3))
    m0 = plant.reset(q0)
    ctl = HRIController(robot, trajectory, config, psi_q0=true_parameters(robot))
    stream: list[Measurement] = []
    simulate(plant, ctl, NoHuman(), settle_s + steps * 1e-3, measurement=m0,
             callback=lambda k, meas, tau, signals: stream.append(meas))
    return stream[-steps:]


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


def _timeit_inner(fn, reps: int, blocks: int = 5) -> np.ndarray:
    """As :func:`_timeit`, for a ``fn(i)`` that times its own part and returns it [ns]."""
    best = None
    for _ in range(blocks):
        out = np.array([fn(i) for i in range(reps)], dtype=float)
        if best is None or np.median(out) < np.median(best):
            best = out
    return best / 1e3  # µs


def bench(name: str, steps: int, composite_every: int = 1, intent: str = "force") -> dict[str, float]:
    robot = load_robot(name)
    n, m = robot.n, robot.m
    kin = TaskKinematics(robot)
    q0 = robot.q0 if name != "two_link" else np.array([0.776, 1.057])
    x0 = kin.position(q0)
    if m >= 2:
        traj = Circle(center=x0 - 0.05 * np.eye(m)[1], radius=0.05, omega=0.5, u=np.eye(m)[0], v=np.eye(m)[1])
    else:
        traj = Sinusoid(x0, 0.1, 1.0)
    gains = Gains() if name == "two_link" else arm_gains(robot, q0)
    dq_lb = 2.5 if name == "two_link" else 1.0
    cfg = ControllerConfig(gains=gains, D_q_lower_bound=dq_lb, validate_measurements=False,
                           composite_every=composite_every, intent=intent)
    meas = closed_loop_stream(robot, traj, cfg, q0, steps)
    ctl = HRIController(robot, traj, cfg, psi_q0=true_parameters(robot))
    rng = np.random.default_rng(0)
    qs = np.array([m.q for m in meas])
    dqs = np.array([m.dq for m in meas])
    saturated = np.zeros(steps, dtype=bool)

    def one_step(i):
        if i == 0:  # each block replays the same stream from a reset (not timed)
            ctl.reset(meas[0])
        ctl.step(meas[i])
        saturated[i] = ctl.saturated

    t_step = _timeit(one_step, steps)
    # the Pinocchio calls of one step, same states
    kin2 = TaskKinematics(robot)
    reg = Regressors(robot)
    a = rng.standard_normal(n)
    t_kin = _timeit(lambda i: kin2.update(qs[i], dqs[i]), steps)
    t_sl3 = _timeit(lambda i: reg.slotine_li(qs[i], dqs[i], dqs[i], a), steps)
    t_sl2 = _timeit(lambda i: reg.slotine_li(qs[i], dqs[i], dqs[i], a, keep_gravity=False), steps)

    def mr(i):  # as in the step: Y_g from slotine_li, joint kinematics from TaskKinematics
        kin2.update(qs[i], dqs[i])
        reg.slotine_li(qs[i], dqs[i], dqs[i], a)
        t0 = time.perf_counter_ns()
        reg.momentum_and_rest(qs[i], dqs[i], reg.last_gravity, kin2.data)
        return time.perf_counter_ns() - t0

    t_mr = _timeit_inner(mr, steps)
    model, data = robot.model, robot.model.createData()
    t_raw3 = _timeit(lambda i: (pin.computeJointTorqueRegressor(model, data, qs[i], dqs[i], a),
                                pin.computeJointTorqueRegressor(model, data, qs[i], dqs[i], a),
                                pin.computeJointTorqueRegressor(model, data, qs[i], dqs[i], a)), steps)
    t_raw2 = _timeit(lambda i: (pin.computeJointTorqueRegressor(model, data, qs[i], dqs[i], a),
                                pin.computeJointTorqueRegressor(model, data, qs[i], dqs[i], a)), steps)
    kin_raw = _timeit(lambda i: (pin.computeJointJacobiansTimeVariation(model, data, qs[i], dqs[i]),
                                 pin.updateFramePlacement(model, data, kin2.frame_id),
                                 pin.getFrameJacobian(model, data, kin2.frame_id, pin.LOCAL_WORLD_ALIGNED),
                                 pin.getFrameJacobianTimeVariation(model, data, kin2.frame_id,
                                                                   pin.LOCAL_WORLD_ALIGNED)), steps)
    nb = model.njoints

    def raw_mr(i):  # the joint kinematics are those of computeJointJacobiansTimeVariation (kin_raw)
        pin.computeJointJacobiansTimeVariation(model, data, qs[i], dqs[i])
        t0 = time.perf_counter_ns()
        for j in range(1, nb):
            pin.getJointVelocityDerivatives(model, data, j, pin.LOCAL)
        return time.perf_counter_ns() - t0

    t_raw_mr = _timeit_inner(raw_mr, steps)
    med = {k: float(np.median(v)) for k, v in
           {"step": t_step, "kin": t_kin, "sl3": t_sl3, "sl2": t_sl2, "momentum_and_rest": t_mr,
            "raw3": t_raw3, "raw2": t_raw2, "kin_raw": kin_raw, "raw_mr": t_raw_mr}.items()}
    med["step_mean"] = float(np.mean(t_step))
    e = composite_every  # one step in e runs the filtered regressor (3 regressor calls), the others 2
    med["pin_raw"] = med["kin_raw"] + (med["raw3"] + (e - 1) * med["raw2"] + med["raw_mr"]) / e
    med["step_p90"] = float(np.percentile(t_step, 90))
    med["slotine_li"] = (med["sl3"] + (e - 1) * med["sl2"]) / e
    med["pinocchio"] = med["kin"] + med["slotine_li"] + med["momentum_and_rest"] / e
    med["saturated"] = float(np.mean(saturated))
    med["n"], med["p"] = n, reg.p
    return med


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--robots", nargs="+", default=["two_link", "ur5", "panda"])
    parser.add_argument("--composite-every", type=int, nargs="+", default=[1, 4])
    parser.add_argument("--intents", nargs="+", default=["force"], choices=["force", "tau_o", "tau_ext"])
    args = parser.parse_args()
    print(f"load: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores (1-min average; the figures are from the"
          " least disturbed of 5 blocks)")
    print("step: one HRIController.step (median, mean, p90); sat = share of steps with saturated torque.\n"
          "  Beside it, same run, same states: kin/Y_SL/W = sea_hri calls (TaskKinematics.update,\n"
          "  Regressors.slotine_li averaged over the 3-call and 2-call steps, momentum_and_rest as the\n"
          "  step calls it), raw = the bare Pinocchio calls the step makes (W's share divided by every).\n"
          "  ratio_mod = step / (kin + Y_SL + W/every), ratio_raw = step / raw.  [µs]")
    print(f"{'robot':9s} {'intent':>7s} {'every':>5s} {'n':>2s} {'p':>3s} {'step':>6s} {'mean':>6s} {'p90':>6s} {'sat':>4s} "
          f"{'kin':>5s} {'Y_SL':>5s} {'W':>5s} {'raw':>5s} {'ratio_mod':>9s} {'ratio_raw':>9s}")
    for every, intent in [(e, i) for e in args.composite_every for i in args.intents]:
        for name in args.robots:
            r = bench(name, args.steps, every, intent)
            print(f"{name:9s} {intent:>7s} {every:5d} {r['n']:2d} {r['p']:3d} {r['step']:6.1f} {r['step_mean']:6.1f} "
                  f"{r['step_p90']:6.1f} {100 * r['saturated']:3.0f}% {r['kin']:5.1f} {r['slotine_li']:5.1f} "
                  f"{r['momentum_and_rest']:5.1f} {r['pin_raw']:5.1f} {r['step'] / r['pinocchio']:9.2f} "
                  f"{r['step'] / r['pin_raw']:9.2f}")


if __name__ == "__main__":
    main()
