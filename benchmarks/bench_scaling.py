"""Cost of the control step and of the plant step against the number of joints.

Serial chains of ``n`` revolute joints (axes alternating z, y, y, ...; total length 1 m, total mass
10 kg, spread evenly; SEA K = 2000 N·m/rad, B = 0.5 kg·m², D_θ = 2, D_q = 1 on every joint) are
written to a temporary URDF and loaded with :func:`sea_hri.load_robot`. For each ``n``:

* control: one :class:`sea_hri.control.HRIController` step (position task at the tip, a 2 cm
  circle, gains as in ``bench_controller.py``) on prescribed states (joint sinusoids), beside
  its bare Pinocchio calls (kinematics, 2-3 ``computeJointTorqueRegressor``, the joint velocity
  derivatives), and the regressor's width ``p`` and its base-parameter rank ``r``;
* plant: one RK4 substep of :class:`sea_hri.ElasticJointPlant` (``dt = control period``, so one
  substep per ``step``), beside its 4 bare ``pin.aba`` calls.

The growth per doubling of ``n`` is printed for each column.

Run: ``python benchmarks/bench_scaling.py [--joints 3 7 14 28 56] [--steps 400]``.
Medians [µs], best of 5 blocks; the 1-min load average is printed (the machine may be shared).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_controller as bc

from sea_hri import ElasticJointPlant, Measurement, PlantConfig, load_robot
from sea_hri.control import ControllerConfig, Gains, HRIController
from sea_hri.control.trajectory import Circle
from sea_hri.model.kinematics import TaskKinematics
from sea_hri.model.regressor import BaseParameters, Regressors, true_parameters

SEA = 'stiffness="2000" rotor_inertia="0.5" rotor_damping="2" link_damping="1" torque_limit="1000"'


def chain_urdf(n: int) -> str:
    """URDF of an ``n``-joint serial chain (1 m, 10 kg in all) with ``<sea>`` on every joint."""
    length, mass = 1.0 / n, 10.0 / n
    izz = mass * length * length / 12.0
    parts = ['<?xml version="1.0"?>', f'<robot name="chain{n}">', '  <link name="base"/>']
    for i in range(n):
        parts.append(
            f'  <link name="link{i}"><inertial><origin xyz="0 0 {length / 2}"/><mass value="{mass}"/>'
            f'<inertia ixx="{izz}" ixy="0" ixz="0" iyy="{izz}" iyz="0" izz="{1e-3 * mass}"/></inertial></link>'
        )
        axis = "0 0 1" if i % 3 == 0 else "0 1 0"
        parent = "base" if i == 0 else f"link{i - 1}"
        z = 0.0 if i == 0 else length
        parts.append(
            f'  <joint name="j{i}" type="revolute"><parent link="{parent}"/><child link="link{i}"/>'
            f'<origin xyz="0 0 {z}"/><axis xyz="{axis}"/>'
            f'<limit lower="-3" upper="3" effort="1000" velocity="10"/></joint>'
        )
        parts.append(
            f'  <transmission name="t{i}"><joint name="j{i}"/><sea {SEA}/></transmission>'
        )
    parts.append('  <link name="tip"/>')
    parts.append(f'  <joint name="tip_fixed" type="fixed"><parent link="link{n - 1}"/><child link="tip"/>'
                 f'<origin xyz="0 0 {length}"/></joint>')
    parts.append("</robot>")
    return "\n".join(parts)


def _chain_gains(robot, q0: np.ndarray) -> Gains:
    """``bench_controller.arm_gains`` (``K_q = 25 diag M(q0)``) without its rounding to 3 decimals, which
    zeroes the tip joints of long light chains."""
    M = pin.crba(robot.model, robot.model.createData(), robot.configuration(q0))
    K_q = tuple(float(v) for v in 25.0 * np.diag(M))
    return Gains(alpha_q=4.0, K_q=K_q, alpha_theta=100.0, K_theta=150.0, beta=500.0, K_e=1e4, R=5.0)


def measure(n: int, steps: int, folder: Path) -> dict[str, float]:
    path = folder / f"chain{n}.urdf"
    path.write_text(chain_urdf(n))
    q0 = np.array([0.0 if i % 3 == 0 else 1.2 / n for i in range(n)])  # a bend: no singularity at start
    robot = load_robot(path, task_frame="tip", q0=q0)
    kin = TaskKinematics(robot)
    x0 = kin.position(q0)
    traj = Circle(center=x0 - np.array([0.0, 0.02, 0.0]), radius=0.02, omega=0.5,
                  u=np.array([1.0, 0.0, 0.0]), v=np.array([0.0, 1.0, 0.0]))
    gains = _chain_gains(robot, q0)
    cfg = ControllerConfig(gains=gains, D_q_lower_bound=1.0, validate_measurements=False)
    ctl = HRIController(robot, traj, cfg, psi_q0=true_parameters(robot))
    # prescribed states (each joint 0.05 rad sinusoids, springs deflected 1 mrad): the step's cost does
    # not depend on the closed loop being stable, and light chains with stiff SEAs need a plant step
    # below 1e-4 s (issue 9)
    t = 1e-3 * np.arange(steps + 1)[:, None]
    phase = np.arange(n)[None, :]
    qs_all = q0 + 0.05 * np.sin(t + phase)
    dqs_all = 0.05 * np.cos(t + phase)
    meas = [Measurement(float(t[k, 0]), qs_all[k], dqs_all[k], qs_all[k] + 1e-3, dqs_all[k], f_e=np.zeros(3))
            for k in range(steps + 1)]
    saturated = np.zeros(steps, dtype=bool)

    def one(i: int) -> None:
        if i == 0:
            ctl.reset(meas[0])
        ctl.step(meas[i])
        saturated[i] = ctl.saturated

    t_step = float(np.median(bc._timeit(one, steps)))
    model, data = robot.model, robot.model.createData()
    qs = [mm.q for mm in meas]
    dqs = [mm.dq for mm in meas]
    a = np.ones(n)
    fid = kin.frame_id
    lwa = pin.LOCAL_WORLD_ALIGNED
    t_kin = float(np.median(bc._timeit(lambda i: (
        pin.computeJointJacobiansTimeVariation(model, data, qs[i], dqs[i]),
        pin.updateFramePlacement(model, data, fid),
        pin.getFrameJacobian(model, data, fid, lwa),
        pin.getFrameJacobianTimeVariation(model, data, fid, lwa)), steps)))
    t_reg = float(np.median(bc._timeit(lambda i: pin.computeJointTorqueRegressor(model, data, qs[i], dqs[i], a),
                                       steps)))

    def vel_der(i: int) -> None:
        for j in range(1, model.njoints):
            pin.getJointVelocityDerivatives(model, data, j, pin.LOCAL)

    t_vd = float(np.median(bc._timeit(vel_der, steps)))
    pin_raw = t_kin + 3 * t_reg + t_vd
    # plant: one RK4 substep per step() (dt = control period), and 4 bare aba calls
    plant1 = ElasticJointPlant(robot, PlantConfig(control_dt_s=1e-3, dt_s=1e-3))
    tau = plant1.reset(q0).tau_o.copy()
    t_plant = float(np.median(bc._timeit(lambda i: plant1.step(tau), steps)))
    v = np.zeros(n)
    t_aba = float(np.median(bc._timeit(lambda i: [pin.aba(model, data, qs[i], v, tau) for _ in range(4)], steps)))
    reg = Regressors(robot)
    base = BaseParameters(reg)
    return {"n": n, "p": reg.p, "r": base.base.size, "step": t_step, "pin": pin_raw, "reg": t_reg,
            "plant": t_plant, "aba4": t_aba, "sat": float(saturated.mean())}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--joints", type=int, nargs="+", default=[3, 7, 14, 28, 56])
    parser.add_argument("--steps", type=int, default=400)
    args = parser.parse_args()
    print(f"load: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores (1-min average). Medians [µs].")
    print("  step = HRIController.step; pin = its bare Pinocchio calls (kin + 3 regressors + velocity derivatives);")
    print("  reg = one computeJointTorqueRegressor; plant = one RK4 substep of ElasticJointPlant; aba4 = 4 pin.aba;\n"
          "  p = regressor columns, r = base parameters; sat = share of steps with saturated torque")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.joints:
            rows.append(measure(n, args.steps, Path(tmp)))
    print(f"{'n':>3s} {'p':>4s} {'r':>4s} {'step':>8s} {'pin':>7s} {'ratio':>6s} {'reg':>7s} "
          f"{'plant':>8s} {'aba4':>7s} {'ratio':>6s} {'sat':>4s}")
    for r in rows:
        print(f"{r['n']:3d} {r['p']:4d} {r['r']:4d} {r['step']:8.1f} {r['pin']:7.1f} {r['step'] / r['pin']:6.2f} "
              f"{r['reg']:7.1f} {r['plant']:8.1f} {r['aba4']:7.1f} {r['plant'] / r['aba4']:6.2f} {100 * r['sat']:3.0f}%")
    print("growth per step of the list (ratio of consecutive rows):")
    for a, b in zip(rows, rows[1:]):
        print(f"  {a['n']:2d} -> {b['n']:2d}: step x{b['step'] / a['step']:.2f}, regressor x{b['reg'] / a['reg']:.2f}, "
              f"plant x{b['plant'] / a['plant']:.2f}, aba x{b['aba4'] / a['aba4']:.2f}")


if __name__ == "__main__":
    main()
