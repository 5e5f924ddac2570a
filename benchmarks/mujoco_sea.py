"""A MuJoCo model of an SEA robot, built from the Pinocchio model (benchmark use only).

MuJoCo cannot resolve ``package://`` meshes, so the MJCF is written from the Pinocchio
model's kinematic tree and inertias, without geometry (no contacts):

* one body per Pinocchio joint, placed by ``model.jointPlacements`` (parent joint frame),
  with a ``hinge`` about the joint axis (damping ``D_q``) and the body inertia
  ``model.inertias`` (mass, centre of mass, rotational inertia at the centre of mass, in the
  joint frame; fixed children such as Panda's hand and locked fingers are already merged);
* one rotor per joint: a world-fixed body with a hinge (damping ``D_θ``) whose inertia
  about the axis is ``B`` (centre of mass on the axis: no gravity torque), so
  ``B θ'' = τ − D_θ θ' − K(θ − q)`` (4);
* one fixed tendon per joint, length ``q − θ`` (coefficients +1 on the link hinge, −1 on
  the rotor hinge), stiffness ``K``, spring length 0: it adds ``−K(q − θ)`` to the link and
  ``−K(θ − q)`` to the rotor, the spring of (3)-(4);
* a ``motor`` actuator per rotor (``τ``) and, for the task force, one ``general`` actuator per
  task row on a site at the task frame with a world-fixed ``refsite``: MuJoCo recomputes its
  moment arm (``Jᵀ`` of the site, world axes) at every RK4 stage, as our plant does.

Usage (from ``benchmarks/``)::

    from mujoco_sea import MujocoSEA, build_mjcf
    xml = build_mjcf(robot, timestep=1e-4)       # the MJCF text
    sim = MujocoSEA(robot, timestep=1e-4)
    sim.reset(q0, robot.static_equilibrium_theta(q0))
    sim.step(tau, f_e, nstep=10)                 # τ, f_e held over 10 steps = 1 ms
    sim.q, sim.theta                             # link and motor angles [rad]

Checked by ``bench_plant.py``: at the same RK4 step (1.6e-5 s), MuJoCo and
``ElasticJointPlant`` agree to 8e-12 - 1e-11 rad over 3 s on two_link, ur5 and panda, and at
every coarser step their errors against the converged run are equal to 2-3 digits.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

import mujoco

from sea_hri.model.robot import TASK_KINDS, SEARobot

_AXES = {"RX": (1.0, 0.0, 0.0), "RY": (0.0, 1.0, 0.0), "RZ": (0.0, 0.0, 1.0)}


def _fmt(values) -> str:
    return " ".join(repr(float(v)) for v in np.asarray(values).reshape(-1))


def _axis(joint: pin.JointModel) -> np.ndarray:
    name = joint.shortname()
    for key, axis in _AXES.items():
        if name == f"JointModel{key}":
            return np.array(axis)
    if name == "JointModelRevoluteUnaligned":
        return np.asarray(joint.extract().axis, dtype=float)
    raise ValueError(f"mujoco_sea supports revolute joints only, not {name}")


def build_mjcf(robot: SEARobot, timestep: float) -> str:
    """MJCF text of ``robot`` with an SEA on every joint (see the module docstring)."""
    model = robot.model
    if robot.has_continuous_joints:
        raise ValueError("mujoco_sea: continuous joints are not supported")
    sea = robot.sea
    children: dict[int, list[int]] = {}
    for j in range(1, model.njoints):
        children.setdefault(model.parents[j], []).append(j)

    def body(j: int, indent: str) -> str:
        placement = model.jointPlacements[j]
        quat = pin.Quaternion(placement.rotation)  # coeffs x, y, z, w
        inertia = model.inertias[j]
        I = inertia.inertia
        mass = max(inertia.mass, 1e-9)
        name = model.names[j]
        i = j - 1
        lines = [
            f'{indent}<body name="{name}_link" pos="{_fmt(placement.translation)}" '
            f'quat="{_fmt([quat.w, quat.x, quat.y, quat.z])}">',
            f'{indent}  <joint name="{name}" type="hinge" axis="{_fmt(_axis(model.joints[j]))}" '
            f'damping="{_fmt(sea.D_q[i])}" limited="false"/>',
            f'{indent}  <inertial pos="{_fmt(inertia.lever)}" mass="{_fmt(mass)}" '
            f'fullinertia="{_fmt([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]])}"/>',
        ]
        if robot.task.kind != "joint":
            frame = model.frames[model.getFrameId(robot.task.frame)]
            if frame.parentJoint == j:
                fq = pin.Quaternion(frame.placement.rotation)
                lines.append(f'{indent}  <site name="task_site" pos="{_fmt(frame.placement.translation)}" '
                             f'quat="{_fmt([fq.w, fq.x, fq.y, fq.z])}"/>')
        for c in children.get(j, []):
            lines.append(body(c, indent + "  "))
        lines.append(f"{indent}</body>")
        return "\n".join(lines)

    tree = "\n".join(body(j, "    ") for j in children.get(0, []))
    rotors = "\n".join(
        f'    <body name="{name}_rotor"><joint name="{name}_rotor" type="hinge" axis="0 0 1" '
        f'damping="{_fmt(sea.D_theta[i])}" limited="false"/>'
        f'<inertial pos="0 0 0" mass="1" diaginertia="{_fmt([sea.B[i]] * 3)}"/></body>'
        for i, name in enumerate(robot.joint_names)
    )
    tendons = "\n".join(
        f'    <fixed name="{name}_spring" stiffness="{_fmt(sea.K[i])}" springlength="0">'
        f'<joint joint="{name}" coef="1"/><joint joint="{name}_rotor" coef="-1"/></fixed>'
        for i, name in enumerate(robot.joint_names)
    )
    motors = [f'    <motor name="{name}_motor" joint="{name}_rotor" gear="1" ctrllimited="false"/>'
              for name in robot.joint_names]
    rows = TASK_KINDS[robot.task.kind]
    if rows is None:
        forces = [f'    <motor name="{name}_human" joint="{name}" gear="1" ctrllimited="false"/>'
                  for name in robot.joint_names]
    else:
        forces = []
        for r in rows:
            gear = [0.0] * 6
            gear[r] = 1.0
            forces.append(f'    <general name="human_{"xyz"[r]}" site="task_site" refsite="world_ref" '
                          f'gear="{_fmt(gear)}" ctrllimited="false"/>')
    g = model.gravity.linear
    return f"""<mujoco model="{robot.name}_sea">
  <compiler angle="radian" autolimits="false"/>
  <option timestep="{_fmt(timestep)}" integrator="RK4" gravity="{_fmt(g)}">
    <flag contact="disable" constraint="disable"/>
  </option>
  <worldbody>
    <site name="world_ref" pos="0 0 0"/>
{tree}
{rotors}
  </worldbody>
  <tendon>
{tendons}
  </tendon>
  <actuator>
{chr(10).join(motors + forces)}
  </actuator>
</mujoco>
"""


class MujocoSEA:
    """MuJoCo RK4 simulation of the SEA robot; ``q`` are qpos[:n], ``θ`` qpos[n:2n]."""

    def __init__(self, robot: SEARobot, timestep: float) -> None:
        self.robot = robot
        self.n = robot.n
        self.xml = build_mjcf(robot, timestep)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        assert self.model.nq == 2 * self.n and self.model.nu == self.n + robot.m

    def reset(self, q: np.ndarray, theta: np.ndarray) -> None:
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[: self.n] = q
        self.data.qpos[self.n:] = theta
        mujoco.mj_forward(self.model, self.data)

    def step(self, tau: np.ndarray, f_e: np.ndarray | None, nstep: int) -> None:
        """Hold ``τ`` and ``f_e`` over ``nstep`` MuJoCo steps (one control period)."""
        ctrl = self.data.ctrl
        ctrl[: self.n] = tau
        ctrl[self.n:] = 0.0 if f_e is None else f_e
        mujoco.mj_step(self.model, self.data, nstep)

    @property
    def q(self) -> np.ndarray:
        return self.data.qpos[: self.n]

    @property
    def theta(self) -> np.ndarray:
        return self.data.qpos[self.n:]
