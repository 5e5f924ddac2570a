"""Building a scenario into objects: robot, plant, controller, human, trajectory."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from ..control.baselines import (
    HardSwitchConfig,
    HardSwitchController,
    ImpedanceSwitchConfig,
    ImpedanceSwitchController,
    SwitchCommon,
)
from ..control.controller import ControllerConfig, HRIController
from ..control.gains import Gains
from ..control.trajectory import Trajectory
from ..control.tuning import tuned_gains
from ..core.errors import ConfigError, RobotModelError, SeaHriError
from ..core.protocols import Controller
from ..core.tables import Table
from ..interaction.human import HumanModel, NoHuman, PiecewiseForce, RampHoldForce, SinusoidForce
from ..interaction.obstacles import Obstacle, task_point
from ..interaction.virtual_hand import HandPushes, VirtualHand
from ..model.ik import solve_ik
from ..model.kinematics import check_task_rank, task_rotation
from ..model.loading import load_robot
from ..model.regressor import Regressors, true_parameters
from ..model.robot import SEARobot
from ..sim.plant import ElasticJointPlant, PlantConfig, check_plant_step, stable_plant_step
from .reading import dataclass_from_table
from .schema import GAIN_KEYS, Scenario, thaw


@dataclass
class Setup:
    """What :func:`build` makes from a scenario.

    Attributes:
        scenario: The scenario.
        robot: The SEA robot.
        trajectory: Desired trajectory (task units, time in s).
        human: Human model (``f_e`` in N, or N·m for a joint task).
        controller: The controller (proposed ``HRIController`` or a baseline of
            :mod:`sea_hri.control.baselines`).
        plant: The simulated plant.
        obstacles: The obstacles.
        q0: Initial joint coordinates [rad].
        gains: The ``Gains`` in effect.
        hand: The virtual hand (``None`` unless ``human.kind = virtual_hand``; it is then :attr:`human` too).
    """

    scenario: Scenario
    robot: SEARobot
    trajectory: Trajectory
    human: HumanModel
    controller: Controller
    plant: ElasticJointPlant
    obstacles: tuple[Obstacle, ...]
    q0: np.ndarray
    gains: Gains
    hand: VirtualHand | None = None


def build_robot(scenario: Scenario) -> SEARobot:
    """Load the scenario's robot.

    Raises:
        ConfigError: the robot cannot be loaded (message names ``robot.source`` and the cause).
    """
    r = scenario.robot
    try:
        return load_robot(
            r.source,
            sea_file=r.sea_file,
            sea_overrides=r.sea_overrides(),
            locked_joints=dict(r.locked_joints) if r.locked_joints is not None else None,
            task_frame=r.task_frame,
            task=r.task,
            task_offset_m=r.task_offset_m,
        )
    except SeaHriError as exc:
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError(f"robot.source = {r.source!r}: {exc}", key="robot.source") from exc


def initial_configuration(scenario: Scenario, robot: SEARobot) -> np.ndarray:
    """Initial joint coordinates [rad]: ``initial.q0_rad``, the IK solution of ``initial.x0``,
    or the robot's ``q0``.

    Raises:
        ConfigError: wrong length (names the key) or IK failure.
    """
    init = scenario.initial
    n = robot.n
    if init.q0_rad is not None:
        if len(init.q0_rad) != n:
            raise ConfigError(
                f"initial.q0_rad has {len(init.q0_rad)} entries; robot {robot.name!r} has {n} joints",
                key="initial.q0_rad",
            )
        return np.array(init.q0_rad)
    if init.x0 is not None:
        if len(init.x0) != robot.m:
            key = f"initial.x0_{'rad' if robot.task.kind == 'joint' else 'm'}"
            raise ConfigError(f"{key} has {len(init.x0)} entries; the task has {robot.m} coordinates", key=key)
        # the robot's q0 as a list of the same floats (solve_ik copies the seed into an array)
        seed = init.ik_seed_q_rad if init.ik_seed_q_rad is not None else robot.q0
        if len(seed) != n:
            raise ConfigError(
                f"initial.ik_seed_q_rad has {len(seed)} entries; robot {robot.name!r} has {n} joints",
                key="initial.ik_seed_q_rad",
            )
        return solve_ik(robot, init.x0, seed)
    return np.array(robot.q0)


def with_held_orientation(scenario: Scenario, robot: SEARobot) -> SEARobot:
    """A ``pose``-task robot whose held orientation ``R_c`` is the scenario's:
    ``trajectory.orientation_rpy_rad`` (roll, pitch, yaw [rad] about world x, y, z), else the task
    frame's orientation at the initial configuration (:func:`initial_configuration`).

    Raises:
        ConfigError: ``initial.x0_m`` given (a pose task starts from joint coordinates).
    """
    if scenario.initial.x0 is not None:
        raise ConfigError(
            "initial.x0_m: a 'pose' task starts from initial.q0_rad (or the robot's q0), not a task-space start",
            key="initial.x0_m",
        )
    rpy = scenario.trajectory.orientation_rpy_rad
    if rpy is not None:
        rotation = pin.rpy.rpyToMatrix(*rpy)
    else:
        rotation = task_rotation(
            robot.with_task(dataclasses.replace(robot.task, rotation=None)), initial_configuration(scenario, robot)
        )
    return robot.with_task(dataclasses.replace(robot.task, rotation=tuple(map(tuple, rotation))))


def _name_gain_keys(message: str) -> str:
    """Rewrite ``gain K_q`` (a ``Gains`` field) as the scenario key ``controller.gains.K_q_Nms_per_rad``."""
    for file_key, fld in GAIN_KEYS.items():
        message = message.replace(f"gain {fld} ", f"controller.gains.{file_key} ")
    return message.replace("gain R ", "controller.intent.R ").replace("gain kappa ", "controller.intent.kappa ")


def _renamed(exc: ConfigError) -> ConfigError:
    """``exc`` (same type, a ``GainConditionError`` stays one) with the ``Gains`` fields named as scenario keys."""
    return type(exc)(_name_gain_keys(str(exc)), key=exc.key)


def build_gains(scenario: Scenario, robot: SEARobot | None = None) -> Gains:
    """The :class:`sea_hri.control.gains.Gains` of the scenario.

    Args:
        scenario: The scenario.
        robot: If given, per-joint gains must have 1 or ``n`` entries (``L_q``: 1 or ``p``, the
            number of parameters of ``ψ_q``).

    With ``[controller] gains = "auto"`` the gains are designed for ``robot`` (required then) and
    the control rate by :func:`sea_hri.control.tuning.tuned_gains` around the initial configuration, for the
    ``link_velocity`` of ``[controller.config]`` (default ``"measured"``) and the
    ``gains_stiffness_tolerance`` (cached per robot, SEA, configuration, rate, link velocity and tolerance).

    Raises:
        ConfigError: invalid gain; the message names the ``controller.gains`` key.
    """
    if scenario.controller.auto_gains:
        if robot is None:
            raise ConfigError(
                'controller.gains = "auto" needs the robot to design the gains for', key="controller.gains"
            )
        base = Gains(R=scenario.controller.R, kappa=scenario.controller.kappa)
        center = initial_configuration(scenario, robot)
        link_velocity = str(dict(scenario.controller.config).get("link_velocity", "measured"))
        tolerance = scenario.controller.gains_stiffness_tolerance
        return tuned_gains(
            robot,
            scenario.control_dt_s,
            base=base,
            center=center,
            link_velocity=link_velocity,
            stiffness_tolerance=tolerance,
        ).gains
    if robot is not None:
        inverse = {fld: key for key, fld in GAIN_KEYS.items()}
        for fld, value in scenario.controller.gains:
            if not isinstance(value, tuple) or len(value) == 1:
                continue
            if fld == "L_q":
                allowed = (Regressors(robot).p,)  # one per parameter of ψ_q
            else:
                allowed = (robot.n,)
            if len(value) not in allowed:
                key = f"controller.gains.{inverse[fld]}"
                raise ConfigError(
                    f"{key} has {len(value)} entries; give 1 or "
                    f"{' or '.join(map(str, allowed))} (robot {robot.name!r} has {robot.n} joints)",
                    key=key,
                )

    try:
        return Gains(**scenario.controller.gain_values())
    except ConfigError as exc:
        raise _renamed(exc) from exc


def build_human(scenario: Scenario, robot: SEARobot, trajectory: Trajectory) -> tuple[HumanModel, VirtualHand | None]:
    """``(human model, virtual hand or None)``; forces in N (N·m for a joint task).

    Raises:
        ConfigError: force vectors of the wrong dimension (names the key).
    """
    h = scenario.human
    m = robot.m
    unit = "Nm" if robot.task.kind == "joint" else "N"
    for push in h.pushes:
        if len(push.magnitude) not in (1, m):
            key = f"{push.key}.magnitude_{unit}"
            raise ConfigError(f"{key} has {len(push.magnitude)} entries; the task has {m}", key=key)
    if h.kind == "none":
        return NoHuman(), None
    # force vectors of one entry are repeated to the m task coordinates
    if h.kind == "ramp_hold":
        p = h.pushes[0]
        return RampHoldForce(p.t1_s, p.t2_s, p.ramp_s, np.broadcast_to(p.magnitude, (m,))), None
    if h.kind == "pushes":
        return PiecewiseForce(
            [RampHoldForce(p.t1_s, p.t2_s, p.ramp_s, np.broadcast_to(p.magnitude, (m,))) for p in h.pushes]
        ), None
    if h.kind == "hand_pushes":
        return HandPushes(trajectory, h.hand_pushes, h.hand_stiffness, h.hand_damping, h.hand_max_force), None
    if h.kind == "sinusoid":
        assert h.amplitude is not None  # HumanSection requires it for a sinusoid
        if len(h.amplitude) not in (1, m):
            key = f"human.amplitude_{unit}"
            raise ConfigError(f"{key} has {len(h.amplitude)} entries; the task has {m}", key=key)
        return SinusoidForce(np.broadcast_to(h.amplitude, (m,)), h.omega_rad_s, h.phase_rad), None
    assert h.hand is not None  # HumanSection requires it for a virtual hand
    obstacle = next(o for o in scenario.obstacles if h.obstacle in (None, o.name))
    hand = VirtualHand(
        trajectory,
        task_point(robot, obstacle.position_m),
        obstacle.bounding_radius_m,
        h.hand,
        appears_at_s=obstacle.appears_at_s,
        disappears_at_s=obstacle.disappears_at_s,
        horizon_s=scenario.simulation.duration_s,
    )
    return hand, hand


#: ``ControllerConfig`` fields a scenario sets outside ``[controller.config]``, and where.
_SET_ELSEWHERE = {
    "gains": "controller.gains",
    "control_dt_s": "simulation.control_rate_hz",
    "intent": "controller.intent.measure",
}


def _controller_config(scenario: Scenario, gains: Gains, robot: SEARobot) -> ControllerConfig:
    """``ControllerConfig`` from ``[controller.config]`` plus the gains, rate and intent.

    ``D_q_lower_bound`` (the friction bound of the gain conditions) defaults to the robot's
    link damping ``D_q`` from its SEA parameters (the simulated truth).
    """
    c = scenario.controller
    t = Table(thaw(c.config) if c.config else {}, "controller.config")
    extra: dict[str, Any] = {
        "gains": gains,
        "control_dt_s": scenario.control_dt_s,
        "intent": c.intent,
        "saturate": c.saturate,
    }
    if c.kind == "printed":  # the printed law's switches first; the table and the rest on top
        preset = ControllerConfig.printed(gains=gains)
        own = ("gains", "control_dt_s", "intent", "saturate", "D_q_lower_bound")
        extra = {f.name: getattr(preset, f.name) for f in dataclasses.fields(preset) if f.name not in own} | extra
        if "gamma_p" not in dict(c.gains):
            extra["gains"] = gains.replace(gamma_p=0.0)
    if not t.has("D_q_lower_bound"):
        extra["D_q_lower_bound"] = tuple(float(v) for v in robot.sea.D_q)
    for reserved, where in _SET_ELSEWHERE.items():
        if t.has(reserved):
            key = f"controller.config.{reserved}"
            raise ConfigError(f"{key} is set elsewhere in the scenario ({where})", key=key)
    return dataclass_from_table(ControllerConfig, t, extra=extra)


def initial_link_estimate(robot: SEARobot, fraction: float, wrong: str = "all") -> np.ndarray:
    """``ψ̂_q(0)`` of ``[estimates]``: ``true_parameters(robot)``, the entries ``wrong`` names scaled by ``fraction``.

    Args:
        robot: The plant's robot (its ``D_q`` is the true link friction).
        fraction: Factor on the scaled entries (``estimates.psi_q_fraction``), >= 0.
        wrong: ``"all"``; ``"gravity"``: the inertial entries (the first ``Regressors(robot).p_inertial``);
            ``"friction"``: the ``n`` link-friction entries after them (``estimates.psi_q_wrong``).
    """
    psi = true_parameters(robot)
    if wrong == "all":
        return fraction * psi
    p_inertial = Regressors(robot).p_inertial
    psi = psi.copy()
    if wrong == "gravity":
        psi[:p_inertial] *= fraction
    else:
        psi[p_inertial : p_inertial + robot.n] *= fraction
    return psi


def build_controller(scenario: Scenario, robot: SEARobot, trajectory: Trajectory, gains: Gains) -> Controller:
    """The controller the scenario asks for (proposed: ``HRIController``; baselines of
    :mod:`sea_hri.control.baselines`)."""
    c = scenario.controller
    est = scenario.estimates
    plant_robot = robot
    if est.K_fraction != 1.0:  # the controller's model of the springs; the plant keeps the robot's K
        robot = robot.with_sea(robot.sea.replace(K=np.asarray(robot.sea.K, dtype=float) * est.K_fraction))
    if c.kind in ("proposed", "printed"):
        config = _controller_config(scenario, gains, plant_robot)
        psi_q0 = initial_link_estimate(plant_robot, est.psi_q_fraction, est.psi_q_wrong)
        psi_theta0 = est.psi_theta_fraction * np.array(robot.sea.D_theta)
        try:
            return HRIController(robot, trajectory, config, psi_q0=psi_q0, psi_theta0=psi_theta0)
        except ConfigError as exc:  # GainConditionError included: keep the type
            raise _renamed(exc) from exc
    if c.config:
        raise ConfigError(
            f"controller.config applies to the proposed and printed controllers only (controller.kind = {c.kind!r})",
            key="controller.config",
        )
    if est.psi_q_wrong != "all":
        raise ConfigError(
            f"estimates.psi_q_wrong = {est.psi_q_wrong!r} applies to the proposed and printed controllers only "
            f"(controller.kind = {c.kind!r} scales its gravity model as a whole)",
            key="estimates.psi_q_wrong",
        )
    alpha_theta = float(gains.alpha_theta)
    K_theta = float(np.max(gains.vector("K_theta", robot.n)))
    common = SwitchCommon(
        intent=c.intent,
        R=c.R,
        alpha_theta_per_s=alpha_theta,
        K_theta_Nms_per_rad=K_theta,
        gravity_scale=est.psi_q_fraction,
        derivative_filter_rad_s=c.derivative_filter_rad_s,
        control_dt_s=scenario.control_dt_s,
        saturate=c.saturate,
    )
    # a ControllerSection made in code may leave the baseline's table out: its defaults, as an empty table gives
    if c.kind == "impedance_switch":
        impedance = c.impedance if c.impedance is not None else ImpedanceSwitchConfig()
        return ImpedanceSwitchController(robot, trajectory, common, impedance)
    hard = c.hard if c.hard is not None else HardSwitchConfig()
    return HardSwitchController(robot, trajectory, common, hard)


def build_plant(scenario: Scenario, robot: SEARobot) -> ElasticJointPlant:
    """The :class:`sea_hri.sim.plant.ElasticJointPlant` of the scenario."""
    s, nz = scenario.simulation, scenario.noise
    noise = None if nz.is_zero else nz
    try:
        if s.plant_dt_s is None:
            dt_s = stable_plant_step(robot, s.control_dt_s, s.integrator).dt_s
        else:
            check_plant_step(robot, s.control_dt_s, s.plant_dt_s, s.integrator)
            dt_s = s.plant_dt_s
    except ConfigError as exc:
        raise ConfigError(f"simulation.plant_dt_s: {exc}", key="simulation.plant_dt_s") from exc
    try:
        config = PlantConfig(
            control_dt_s=s.control_dt_s,
            dt_s=dt_s,
            integrator=s.integrator,
            noise=noise,
            saturate_torque=s.saturate_torque,
        )
    except ConfigError as exc:
        raise ConfigError(f"simulation: {exc}", key=exc.key) from exc
    return ElasticJointPlant(robot, config)


def _check_start_rank(robot: SEARobot, q0: np.ndarray) -> None:
    """A task Jacobian rank-deficient at the start is an error naming the frame (key ``initial``)."""
    try:
        check_task_rank(robot, q0, "initial configuration")
    except RobotModelError as exc:
        raise ConfigError(str(exc), key="initial") from exc


def build(scenario: Scenario, robot: SEARobot | None = None) -> Setup:
    """Build everything a run needs.

    Args:
        scenario: The scenario.
        robot: An already loaded robot (skips loading).

    Raises:
        ConfigError: anything inconsistent with the loaded robot (names the key).
    """
    robot = robot if robot is not None else build_robot(scenario)
    pose = robot.task.kind == "pose"
    if pose:
        robot = with_held_orientation(scenario, robot)
    trajectory = scenario.trajectory.build(pose=pose)
    unit = "rad" if robot.task.kind == "joint" else "m"
    if trajectory.m != robot.m:
        raise ConfigError(
            f"trajectory: the {scenario.trajectory.kind} has {trajectory.m} coordinates (trajectory.*_{unit}); "
            f"the task {robot.task.kind!r} of {robot.name!r} has {robot.m}",
            key="trajectory",
        )
    q0 = initial_configuration(scenario, robot)
    gains = build_gains(scenario, robot)
    human, hand = build_human(scenario, robot, trajectory)
    controller = build_controller(scenario, robot, trajectory, gains)
    plant = build_plant(scenario, robot)
    _check_start_rank(robot, q0)
    return Setup(
        scenario=scenario,
        robot=robot,
        trajectory=trajectory,
        human=human,
        controller=controller,
        plant=plant,
        obstacles=scenario.obstacles,
        q0=q0,
        gains=gains,
        hand=hand,
    )
