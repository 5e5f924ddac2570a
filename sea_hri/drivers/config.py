"""Drive configuration files (TOML): drives, node ids, calibration, limits, loop, controller.

Schema (units in the key names where they are not SI-obvious; every unknown key is a
:class:`~sea_hri.core.errors.ConfigError` naming the dotted key)::

    robot = "one_joint"              # shipped robot name or robot .toml / URDF path (relative to this file)
    scenario = "paper_exp1"          # optional: a sea_hri.scenario file (path or shipped name) gives robot, trajectory,
                                     # controller, q0 and (dry run) the human; then omit [controller]
    [loop]
    period_s = 0.001                 # control period = SYNC period
    clock = "real"                   # real | virtual (deterministic, no sleeping)
    duration_s = 4.0
    spin_s = 0.0002                  # busy-wait before each deadline
    linger_after_stop_s = 0.02
    rt_priority = 50                 # optional: SCHED_FIFO priority of the loop thread (Linux, CAP_SYS_NICE)
    [bus]                            # python-can
    interface = "socketcan"          # virtual, socketcan, pcan, kvaser, ...
    channel = "can0"
    bitrate = 1000000
    [driver]                         # optional
    tpdo_timeout_s = 0.0006          # default 0.6 period (virtual clock: 0.1 s of wall time)
    bus_lost_after_cycles = 2
    velocity_cutoff_hz = 30.0
    [[drives]]                       # one per joint, in the robot's joint order
    joint = "joint"
    node_id = 3
    [drives.calibration]             # sea_hri.drivers.calibration.JointCalibration keys
    encoder_counts_per_rev = 4096
    [limits]                         # optional; defaults from the robot
    q_min_rad = [-1.4]               # default: URDF lower limit
    q_max_rad = [1.4]
    dq_max_rad_s = 6.0               # scalar or one per joint
    tau_max_Nm = 40.0                # default: SEA torque limit
    dtau_max_Nm_per_s = 5000.0
    max_age_s = 0.0015               # watchdog, default 1.5 period
    max_skipped_periods = 2
    [controller]                     # when there is no scenario
    kind = "proposed"                # proposed (HRIController) | pd (MotorPDController stand-in)
    intent = "tau_o"                 # proposed only
    trajectory = { kind = "sinusoid", offset = 0.0, amplitude = 0.28, omega = 3.14159 }
    [controller.gains]               # proposed: sea_hri.control.Gains fields (alpha_q, K_q, ..., R, kappa)
    [controller.config]              # proposed: other ControllerConfig fields
    # pd: kp = 200.0, kd = 10.0
    [emulation]                      # --dry-run only
    plant_dt_s = 0.0001
    hold_stiffness_Nm_per_rad = 2000.0
    hold_damping_Nms_per_rad = 20.0
    [blackbox]
    fsync_period_s = 0.2
"""

from __future__ import annotations

import math
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..core.errors import ConfigError
from .calibration import JointCalibration
from .canopen.driver import CanBusConfig, CanopenDriverConfig, DriveConfig
from .rt.loop import LoopConfig
from .safety.safe_state import MotorHold
from .safety.supervisor import SafetyLimits

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

_TOP = {"robot", "scenario", "loop", "bus", "driver", "drives", "limits", "controller", "emulation", "blackbox"}
_LOOP = {"period_s", "clock", "duration_s", "spin_s", "linger_after_stop_s", "switch_interval_s", "rt_priority"}
_BUS = {"interface", "channel", "bitrate"}
_DRIVER = {"tpdo_timeout_s", "bus_lost_after_cycles", "velocity_cutoff_hz", "sdo_timeout_s", "enable_timeout_s"}
_LIMITS = {
    "q_min_rad",
    "q_max_rad",
    "dq_max_rad_s",
    "tau_max_Nm",
    "dtau_max_Nm_per_s",
    "max_age_s",
    "max_skipped_periods",
}
_CONTROLLER = {"kind", "intent", "trajectory", "gains", "config", "kp", "kd"}
_EMULATION = {"plant_dt_s", "hold_stiffness_Nm_per_rad", "hold_damping_Nms_per_rad"}
_BLACKBOX = {"fsync_period_s"}


def _table(doc: Mapping[str, Any], key: str, allowed: set[str], where: str) -> dict[str, Any]:
    value = doc.get(key, {})
    if not isinstance(value, Mapping):
        raise ConfigError(f"{where}{key} must be a table")
    for k in value:
        if k not in allowed:
            raise ConfigError(f"unknown key {where}{key}.{k} (known: {', '.join(sorted(allowed))})")
    return dict(value)


@dataclass(frozen=True)
class DriveSystemConfig:
    """A parsed drive configuration file (see the module docstring). Paths are absolute."""

    source: Path
    robot: str | None
    scenario: Path | None
    loop: LoopConfig
    duration_s: float
    driver: CanopenDriverConfig
    limits: Mapping[str, Any] = field(default_factory=dict)
    controller: Mapping[str, Any] = field(default_factory=dict)
    hold: MotorHold = field(default_factory=MotorHold)
    plant_dt_s: float = 1e-4
    fsync_period_s: float = 0.2

    def safety_limits(self, robot) -> SafetyLimits:
        """Resolve ``[limits]`` against the robot (defaults: URDF limits, SEA ``tau_max``)."""
        n = robot.n
        lim = self.limits

        def vec(key: str, default) -> np.ndarray:
            v = np.asarray(lim.get(key, default), dtype=float)
            if v.ndim == 0:
                v = np.full(n, float(v))
            if v.shape != (n,):
                raise ConfigError(f"limits.{key} must be a scalar or {n} values, got {v.tolist()}")
            return v

        try:
            return SafetyLimits(
                q_min=vec("q_min_rad", robot.lower_limits),
                q_max=vec("q_max_rad", robot.upper_limits),
                dq_max=vec("dq_max_rad_s", 6.0),
                tau_max=vec("tau_max_Nm", robot.sea.tau_max),
                dtau_max=vec("dtau_max_Nm_per_s", 5000.0),
                max_age_s=lim.get("max_age_s"),
                max_skipped_periods=int(lim.get("max_skipped_periods", 2)),
            )
        except ConfigError as exc:
            raise ConfigError(f"{self.source}: {exc}") from None


def parse_drive_config(doc: Mapping[str, Any], source: str | Path = "<config>") -> DriveSystemConfig:
    """Validate a TOML document (already parsed) into a :class:`DriveSystemConfig`."""
    source = Path(source)
    base = source.parent if source.suffix else Path(".")
    for k in doc:
        if k not in _TOP:
            raise ConfigError(f"{source}: unknown top-level key {k!r} (known: {', '.join(sorted(_TOP))})")
    try:
        loop_t = _table(doc, "loop", _LOOP, "")
        duration = float(loop_t.pop("duration_s", 4.0))
        if not (math.isfinite(duration) and duration > 0):
            raise ConfigError(f"loop.duration_s must be positive, got {duration!r}")
        loop = LoopConfig(**loop_t)
        bus = CanBusConfig(**_table(doc, "bus", _BUS, ""))
        drv_t = _table(doc, "driver", _DRIVER, "")
        drives_doc = doc.get("drives")
        if not isinstance(drives_doc, list) or not drives_doc:
            raise ConfigError("key 'drives' must be a non-empty array of tables [[drives]]")
        drives = []
        for i, d in enumerate(drives_doc):
            where = f"drives[{i}]"
            for k in d:
                if k not in ("joint", "node_id", "calibration"):
                    raise ConfigError(f"unknown key {where}.{k} (known: calibration, joint, node_id)")
            if "joint" not in d or "node_id" not in d:
                raise ConfigError(f"{where} needs 'joint' and 'node_id'")
            cal = JointCalibration.from_mapping(d.get("calibration", {}), f"{where}.calibration")
            drives.append(DriveConfig(str(d["joint"]), d["node_id"], cal))
        driver = CanopenDriverConfig(bus, tuple(drives), period_s=loop.period_s, **drv_t)
        limits = _table(doc, "limits", _LIMITS, "")
        controller = _table(doc, "controller", _CONTROLLER, "")
        emu = _table(doc, "emulation", _EMULATION, "")
        hold = MotorHold(emu.get("hold_stiffness_Nm_per_rad", 2000.0), emu.get("hold_damping_Nms_per_rad", 20.0))
        plant_dt = float(emu.get("plant_dt_s", 1e-4))
        bb = _table(doc, "blackbox", _BLACKBOX, "")
    except ConfigError as exc:
        raise ConfigError(f"{source}: {exc}") from None
    except TypeError as exc:
        raise ConfigError(f"{source}: {exc}") from None
    scenario = doc.get("scenario")
    robot = doc.get("robot")
    if scenario is None and robot is None:
        raise ConfigError(f"{source}: give 'robot' (and [controller]) or 'scenario'")
    if scenario is None and not controller:
        raise ConfigError(f"{source}: without 'scenario', a [controller] table is required")
    if robot is not None and not isinstance(robot, str):
        raise ConfigError(f"{source}: 'robot' must be a string")
    if robot is not None and (robot.endswith(".toml") or robot.endswith(".urdf")):
        robot = str((base / robot).resolve())
    scen = None
    if scenario is not None:
        if not isinstance(scenario, str):
            raise ConfigError(f"{source}: 'scenario' must be a path or a shipped scenario name")
        scen = (base / scenario).resolve()
        if not scen.is_file():
            try:  # a shipped scenario name, e.g. "paper_exp1"
                from ..scenario import resolve_scenario_path

                scen = resolve_scenario_path(scenario).resolve()
            except ConfigError as exc:
                raise ConfigError(f"{source}: scenario: {exc}") from None
    return DriveSystemConfig(
        source=source,
        robot=robot,
        scenario=scen,
        loop=loop,
        duration_s=duration,
        driver=driver,
        limits=limits,
        controller=controller,
        hold=hold,
        plant_dt_s=plant_dt,
        fsync_period_s=float(bb.get("fsync_period_s", 0.2)),
    )


def load_drive_config(path: str | Path) -> DriveSystemConfig:
    """Read and validate a drive configuration TOML file."""
    path = Path(path)
    try:
        doc = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"drive config {path} does not exist") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: invalid TOML: {exc}") from None
    return parse_drive_config(doc, path.resolve())


@dataclass
class Assembly:
    """What :func:`assemble` builds: robot, controller, trajectory, initial q, human (or None)."""

    robot: Any
    controller: Any
    trajectory: Any
    q0: np.ndarray
    human: Any = None


def _trajectory(spec: Mapping[str, Any], m: int):
    from ..control.trajectory import Constant, Sinusoid

    kind = spec.get("kind")
    try:
        if kind == "sinusoid":
            return Sinusoid(spec.get("offset", 0.0), spec["amplitude"], spec["omega"], spec.get("phase", 0.0))
        if kind == "constant":
            return Constant(spec["x"])
    except KeyError as exc:
        raise ConfigError(f"controller.trajectory: missing key {exc.args[0]!r}") from None
    raise ConfigError(f"controller.trajectory.kind must be 'sinusoid' or 'constant', got {kind!r}")


def assemble(cfg: DriveSystemConfig) -> Assembly:
    """Load the robot and build the controller (from the scenario, or the inline [controller])."""
    from ..model.loading import load_robot

    if cfg.scenario is not None:
        try:
            from .. import scenario as scen_mod
        except ImportError as exc:  # pragma: no cover - scenario module is part of the package
            raise ConfigError(f"{cfg.source}: 'scenario' needs sea_hri.scenario ({exc})") from None
        sc = scen_mod.load_scenario(cfg.scenario)
        if abs(sc.control_dt_s - cfg.loop.period_s) > 1e-12:
            raise ConfigError(
                f"{cfg.source}: loop.period_s = {cfg.loop.period_s} but the scenario's control period "
                f"is {sc.control_dt_s} (simulation.control_rate_hz)"
            )
        setup = scen_mod.build(sc)
        return Assembly(setup.robot, setup.controller, setup.trajectory, np.asarray(setup.q0, dtype=float), setup.human)
    robot = load_robot(cfg.robot)
    names = tuple(d.joint for d in cfg.driver.drives)
    if names != tuple(robot.joint_names):
        raise ConfigError(
            f"{cfg.source}: drives name joints {list(names)}, the robot {robot.name!r} has "
            f"{list(robot.joint_names)} (same order required)"
        )
    c = cfg.controller
    traj = _trajectory(c.get("trajectory", {}), robot.m)
    kind = c.get("kind", "proposed")
    if kind == "pd":
        from .emulation.standin import MotorPDController

        ctrl = MotorPDController(robot, traj, kp=float(c.get("kp", 200.0)), kd=float(c.get("kd", 10.0)))
    elif kind == "proposed":
        from ..control import ControllerConfig, Gains, HRIController
        from ..model.regressor import true_parameters

        try:
            gains = Gains(**dict(c.get("gains", {})))
            config = ControllerConfig(
                gains=gains,
                control_dt_s=cfg.loop.period_s,
                intent=c.get("intent", "force"),
                **dict(c.get("config", {})),
            )
        except TypeError as exc:
            raise ConfigError(f"{cfg.source}: controller: {exc}") from None
        ctrl = HRIController(robot, traj, config, psi_q0=true_parameters(robot), psi_theta0=np.array(robot.sea.D_theta))
    else:
        raise ConfigError(f"{cfg.source}: controller.kind must be 'proposed' or 'pd', got {kind!r}")
    return Assembly(robot, ctrl, traj, np.asarray(robot.q0, dtype=float))
