"""Cost of the regressors beside the raw Pinocchio calls they make, measured in one run.

Run: ``python benchmarks/bench_regressor.py``. Prints, for the two-link arm, UR5 and Panda
(benchmark SEA parameters on every joint), the median time of

* ``Y_q`` (Slotine–Li, (6)): three ``computeJointTorqueRegressor`` calls (``Y_g`` kept), or two
  (``keep_gravity=False``);
* ``(Y_p, Y_n)``: one regressor call (``Y_g``), forward-kinematics derivatives and one
  ``getJointVelocityDerivatives`` per joint; and as the controller calls it, with ``Y_g`` from
  ``slotine_li`` and the joint kinematics of ``TaskKinematics.data``: the per-joint calls only;
* one :class:`FilteredRegressor` update (W_q of (7)), standalone;

each beside the time of the Pinocchio calls alone, and their ratio.
"""

from __future__ import annotations

import time

import numpy as np
import pinocchio as pin

from sea_hri import load_robot
from sea_hri.model.kinematics import TaskKinematics
from sea_hri.model.regressor import FilteredRegressor, Regressors

BENCH_SEA = dict(K=2000.0, B=0.5, D_theta=2.0, D_q=1.0)


def median_us(fn, repeat: int = 7, number: int = 1000) -> float:
    samples = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        samples.append((time.perf_counter() - t0) / number)
    return 1e6 * float(np.median(samples))


def main() -> None:
    print(f"{'robot':10s} {'quantity':22s} {'ours [µs]':>10s} {'pinocchio calls [µs]':>21s} {'ratio':>6s}")
    for name in ("two_link", "ur5", "panda"):
        robot = load_robot(name)
        robot = robot.with_sea(robot.sea.replace(**BENCH_SEA))
        reg = Regressors(robot)
        filt = FilteredRegressor(reg, lam=20.0, dt=1e-3)
        model, data = robot.model, robot.model.createData()
        rng = np.random.default_rng(0)
        q = robot.random_coordinates(rng)
        dq, v, a = rng.normal(size=(3, robot.n))
        z = np.zeros(robot.n)
        tau = np.zeros(robot.n)
        filt.reset(q, dq, tau)

        h, hv = 0.5 * (dq + v), 0.5 * (dq - v)
        kin = TaskKinematics(robot)
        kin.update(q, dq)
        reg.slotine_li(q, dq, v, a)
        g = reg.last_gravity.copy()

        def raw_slotine():
            pin.computeJointTorqueRegressor(model, data, q, z, z)
            pin.computeJointTorqueRegressor(model, data, q, h, a)
            pin.computeJointTorqueRegressor(model, data, q, hv, z)

        def raw_slotine2():
            pin.computeJointTorqueRegressor(model, data, q, h, a)
            pin.computeJointTorqueRegressor(model, data, q, hv, z)

        def raw_joint_derivatives():
            for j in range(1, model.njoints):
                pin.getJointVelocityDerivatives(model, data, j, pin.LOCAL)

        def raw_momentum():
            pin.computeJointTorqueRegressor(model, data, q, z, z)
            pin.computeForwardKinematicsDerivatives(model, data, q, dq, z)
            raw_joint_derivatives()

        pin.computeForwardKinematicsDerivatives(model, data, q, dq, z)
        rows = [
            ("Y_q (6)", lambda: reg.slotine_li(q, dq, v, a), raw_slotine),
            ("Y_q, 2 calls", lambda: reg.slotine_li(q, dq, v, a, keep_gravity=False), raw_slotine2),
            ("Y_p, Y_n", lambda: reg.momentum_and_rest(q, dq), raw_momentum),
            ("Y_p, Y_n (shared)", lambda: reg.momentum_and_rest(q, dq, g, kin.data), raw_joint_derivatives),
            ("W_q update (7)", lambda: filt.update(q, dq, tau), raw_momentum),
        ]
        for label, ours, raw in rows:
            t_ours, t_raw = median_us(ours), median_us(raw)
            print(f"{name:10s} {label:22s} {t_ours:10.1f} {t_raw:21.1f} {t_ours / t_raw:6.2f}")


if __name__ == "__main__":
    main()
