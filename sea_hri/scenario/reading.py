"""Reading a scenario file into a validated, frozen :class:`~sea_hri.scenario.schema.Scenario`."""

from __future__ import annotations

import dataclasses
import math
import sys
import typing
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, TypeVar

from ..control.baselines import HardSwitchConfig, ImpedanceSwitchConfig
from ..core.errors import ConfigError
from ..core.tables import TASK_UNITS, Table
from ..interaction.obstacles import SHAPES, Obstacle
from ..interaction.virtual_hand import HandPush, VirtualHandConfig
from ..model.loading import list_shipped_robots, shipped_robots_dir
from ..model.robot import SEA_KEYS, TASK_KINDS
from ..sim.integrators import METHODS as INTEGRATORS
from ..sim.noise import NoiseConfig
from .schema import (
    CONTROLLER_KINDS,
    GAIN_KEYS,
    HUMAN_KINDS,
    PSI_Q_WRONG,
    TRAJECTORY_KINDS,
    VECTOR_GAINS,
    ControllerSection,
    EstimatesSection,
    HumanSection,
    InitialSection,
    Push,
    ReportSection,
    RobotSection,
    Scenario,
    SimulationSection,
    TrajectorySection,
    freeze,
)

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

_D = TypeVar("_D")


def _task_kind_of(source: str, base_dir: Path, task: str | None) -> str:
    """Task kind in effect, without loading the robot model."""
    if task is not None:
        return task
    candidate = Path(source)
    description: Path | None = None
    if candidate.suffix == ".toml":
        description = candidate if candidate.is_absolute() else base_dir / candidate
    elif not candidate.suffix and source in list_shipped_robots():
        description = shipped_robots_dir() / f"{source}.toml"
    if description is not None and description.is_file():
        try:
            doc = tomllib.loads(description.read_text())
        except (OSError, tomllib.TOMLDecodeError) as exc:
            raise ConfigError(f"robot.source: cannot read {description}: {exc}", key="robot.source") from exc
        kind = doc.get("robot", {}).get("task", "position")
        return kind if isinstance(kind, str) else "position"
    return "position"


def _resolve_source(source: str, base_dir: Path) -> str:
    candidate = Path(source)
    if candidate.suffix in (".urdf", ".toml") and not candidate.is_absolute():
        resolved = base_dir / candidate
        if resolved.exists():
            return str(resolved)
    return source


def _parse_robot(t: Table, base_dir: Path) -> RobotSection:
    source = t.string("source", required=True)
    source = _resolve_source(source, base_dir)
    sea_file = t.string("sea_file")
    if sea_file is not None and not Path(sea_file).is_absolute():
        sea_file = str(base_dir / sea_file)
    task = t.string("task", choices=sorted(TASK_KINDS))
    frame = t.string("task_frame")
    locked = t.raw("locked_joints")
    locked_values: tuple[tuple[str, float | None], ...] | None = None
    if isinstance(locked, dict):
        bad = {j: v for j, v in locked.items() if isinstance(v, bool) or not isinstance(v, (int, float))}
        if bad:
            raise ConfigError(
                f"robot.locked_joints: values must be numbers [rad or m], got {bad!r}", key="robot.locked_joints"
            )
        locked_values = tuple((str(j), float(v)) for j, v in locked.items())
    elif locked is not None:
        if not isinstance(locked, list) or not all(isinstance(j, str) for j in locked):
            raise ConfigError(
                f"robot.locked_joints must be a list of joint names or a table {{name = value}}, got {locked!r}",
                key="robot.locked_joints",
            )
        locked_values = tuple((j, None) for j in locked)
    offset = t.raw("task_offset_m")
    if offset is not None and (
        not isinstance(offset, list)
        or len(offset) != 3
        or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in offset)
    ):
        raise ConfigError(f"robot.task_offset_m must be 3 numbers [m], got {offset!r}", key="robot.task_offset_m")
    sea = t.table("sea")
    defaults = sea.table("defaults")
    defaults_values = tuple(
        (k, defaults.number(k, required=True, minimum=0.0, allow_inf=True))
        for k in sorted(defaults.doc)
        if k in SEA_KEYS
    )
    defaults.finish()
    joints = sea.table("joints")
    joint_values = []
    for joint in sorted(joints.doc):
        jt = joints.table(joint)
        joint_values.append(
            (
                joint,
                tuple(
                    (k, jt.number(k, required=True, minimum=0.0, allow_inf=True))
                    for k in sorted(jt.doc)
                    if k in SEA_KEYS
                ),
            )
        )
        jt.finish()
    joints.finish()
    sea.finish()
    t.finish()
    return RobotSection(
        source=source,
        sea_file=sea_file,
        sea_defaults=defaults_values,
        sea_joints=tuple(joint_values),
        task=task,
        task_frame=frame,
        locked_joints=locked_values,
        task_offset_m=None if offset is None else (float(offset[0]), float(offset[1]), float(offset[2])),
        task_kind=_task_kind_of(source, base_dir, task),
    )


def _parse_initial(t: Table, kind: str) -> InitialSection:
    x_key = t.task_key("x0", "length", kind)
    section = InitialSection(q0_rad=t.vector("q0_rad"), x0=t.vector(x_key), ik_seed_q_rad=t.vector("ik_seed_q_rad"))
    t.finish()
    return section


def _parse_trajectory(t: Table, kind: str) -> TrajectorySection:
    traj = t.string("kind", required=True, choices=TRAJECTORY_KINDS)
    values: dict[str, Any] = {"kind": traj}
    if traj == "circle":
        values["center"] = t.vector(t.task_key("center", "length", kind), required=True)
        values["radius"] = t.number(t.task_key("radius", "length", kind), required=True, minimum=0.0, strict_min=True)
        values["omega_rad_s"] = t.number("omega_rad_s", required=True)
        values["u"] = t.vector("u")
        values["v"] = t.vector("v")
        values["phase_rad"] = t.number("phase_rad", 0.0)
    elif traj == "sinusoid":
        values["offset"] = t.vector(t.task_key("offset", "length", kind), required=True, allow_scalar=True)
        values["amplitude"] = t.vector(t.task_key("amplitude", "length", kind), required=True, allow_scalar=True)
        values["omega_rad_s"] = t.number("omega_rad_s", required=True)
        values["phase_rad"] = t.number("phase_rad", 0.0)
    else:
        values["x"] = t.vector(t.task_key("x", "length", kind), required=True, allow_scalar=True)
    values["orientation_rpy_rad"] = t.vector("orientation_rpy_rad", size=3)
    t.finish()
    return TrajectorySection(**values)


def dataclass_from_table(
    cls: type[_D], t: Table, extra: Mapping[str, Any] | None = None, skip: Sequence[str] = ()
) -> _D:
    """Build a frozen dataclass from a table whose keys are its field names (nested tables for
    nested dataclass fields); unknown keys name the dotted path.

    Args:
        cls: The dataclass; a ``key`` field, if it has one, receives the table's dotted path.
        t: The table (finished here).
        extra: Field values given by the caller (the table's win).
        skip: Fields the table may not set.

    Raises:
        ConfigError: unknown key, or the dataclass rejects a value (message starts with the path).
    """
    hints = typing.get_type_hints(cls)
    fields = dataclasses.fields(cls)  # type: ignore[arg-type]  # cls is a dataclass (callers' contract)
    known = {f.name: f for f in fields if f.init and f.name not in skip and f.name != "key"}
    values: dict[str, Any] = dict(extra or {})
    for name in list(t.doc):
        if name not in known:
            continue
        hint = hints.get(name)
        nested = _dataclass_type(hint)
        if nested is not None and isinstance(t.doc[name], Mapping):
            values[name] = dataclass_from_table(nested, t.table(name))
            continue
        value = t.raw(name)
        if isinstance(value, list):
            value = tuple(value)
        values[name] = value
    t.finish()
    try:
        if any(f.name == "key" for f in fields):
            values["key"] = t.path
        return cls(**values)
    except ConfigError as exc:
        raise ConfigError(f"{t.path}: {exc}", key=exc.key or t.path) from exc
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{t.path}: {exc}", key=t.path) from exc


def _dataclass_type(hint: Any) -> type | None:
    if dataclasses.is_dataclass(hint) and isinstance(hint, type):
        return hint
    for arg in typing.get_args(hint):
        if dataclasses.is_dataclass(arg) and isinstance(arg, type):
            return arg
    return None


def read_gains(t: Table) -> tuple[tuple[str, float | tuple[float, ...]], ...]:
    """The ``gains`` table of ``t`` (keys of :data:`~sea_hri.scenario.schema.GAIN_KEYS`, units in the
    names) as ``(Gains field, value)`` pairs, in the order of ``GAIN_KEYS``; absent keys are left out.

    Shared by scenarios and drive configurations (one key vocabulary). Vector gains accept a scalar.
    """
    gains_t = t.table("gains")
    gains: list[tuple[str, float | tuple[float, ...]]] = []
    for key, fld in GAIN_KEYS.items():
        if not gains_t.has(key):
            continue
        if fld in VECTOR_GAINS:
            value = gains_t.vector(key, required=True, allow_scalar=True)
            gains.append((fld, value[0] if len(value) == 1 else value))
        else:
            strict = fld != "gamma_p"  # 0 switches the normalised prediction-error term off
            gains.append((fld, gains_t.number(key, required=True, minimum=0.0, strict_min=strict)))
    gains_t.finish()
    return tuple(gains)


INTENT_MEASURES = ("force", "tau_o", "tau_ext")


def intent_radius_key(measure: str, task_kind: str | None = None) -> str:
    """Name of the radius key of an intent measure: ``R_N`` [N] for the force of a Cartesian task,
    ``R_Nm`` [N·m] for a joint torque (``tau_o``, ``tau_ext``, or ``force`` on a ``joint`` task,
    whose "force" is the joint torque ``f_e`` [N·m])."""
    return "R_N" if measure == "force" and task_kind != "joint" else "R_Nm"


def read_intent(t: Table, default_measure: str, task_kind: str | None = None) -> tuple[str, float, float]:
    """The ``intent`` table of ``t``: ``(measure, R, kappa)`` of the weight factor (9)-(10), (65).

    ``measure`` is ``"force"`` (``f_e``: radius ``R_N`` [N], or ``R_Nm`` [N·m] on a ``joint``
    task), ``"tau_o"`` (the raw SEA torque of (65), radius ``R_Nm`` [N·m]) or ``"tau_ext"``
    (the external torque estimated from ``τ_o`` by the momentum observer, radius ``R_Nm``
    [N·m]); the radius key of the other unit is an error. Defaults: ``R = 2.0``, ``kappa = 0.7``.
    """
    intent_t = t.table("intent")
    measure = intent_t.string("measure", default_measure, choices=INTENT_MEASURES)
    right = intent_radius_key(measure, task_kind)
    wrong = "R_Nm" if right == "R_N" else "R_N"
    if intent_t.has(wrong):
        task = " on a joint task" if task_kind == "joint" and measure == "force" else ""
        raise ConfigError(
            f"{intent_t.key(wrong)}: the measure {measure!r}{task} has its radius in "
            f"{'N' if right == 'R_N' else 'N·m'}: use {intent_t.key(right)}",
            key=intent_t.key(wrong),
        )
    R = intent_t.number(right, 2.0, minimum=0.0, allow_inf=True)
    kappa = intent_t.number("kappa", 0.7)
    intent_t.finish()
    return measure, R, kappa


def _parse_controller(t: Table, kind: str) -> ControllerSection:
    ctrl = t.string("kind", "proposed", choices=CONTROLLER_KINDS)
    auto_gains = isinstance(t.raw("gains"), str)  # gains = "auto": designed by sea_hri.control.tuning
    if auto_gains:
        t.string("gains", "auto", choices=("auto",))
        gains: tuple[tuple[str, float | tuple[float, ...]], ...] = ()
    else:
        gains = read_gains(t)
    tolerance = t.number("gains_stiffness_tolerance", 0.0, minimum=0.0)
    if t.has("gains_stiffness_tolerance") and not auto_gains:
        raise ConfigError(
            'controller.gains_stiffness_tolerance is only read with controller.gains = "auto"',
            key="controller.gains_stiffness_tolerance",
        )
    measure, R, kappa = read_intent(t, default_measure="force", task_kind=kind)
    config_t = t.table("config")
    config = tuple((k, freeze(v)) for k, v in sorted(config_t.doc.items()))
    config_t.used.update(config_t.doc)
    impedance = hard = None
    if ctrl == "impedance_switch":
        impedance = _task_unit_dataclass(ImpedanceSwitchConfig, t.table("impedance_switch"), kind)
    elif t.has("impedance_switch"):
        raise ConfigError(
            "controller.impedance_switch is only read when controller.kind = 'impedance_switch'",
            key="controller.impedance_switch",
        )
    if ctrl == "hard_switch":
        hard = _task_unit_dataclass(HardSwitchConfig, t.table("hard_switch"), kind)
    elif t.has("hard_switch"):
        raise ConfigError(
            "controller.hard_switch is only read when controller.kind = 'hard_switch'", key="controller.hard_switch"
        )
    filt = t.number("derivative_filter_rad_s", 50.0, minimum=0.0, strict_min=True)
    saturate = t.boolean("saturate", True)
    if "saturate" in config_t.doc:
        raise ConfigError(
            "controller.config.saturate: set controller.saturate instead", key="controller.config.saturate"
        )
    t.finish()
    return ControllerSection(
        kind=ctrl,
        gains=gains,
        auto_gains=auto_gains,
        gains_stiffness_tolerance=tolerance,
        intent=measure,
        R=R,
        kappa=kappa,
        R_key=intent_radius_key(measure, kind),
        config=config,
        impedance=impedance,
        hard=hard,
        derivative_filter_rad_s=filt,
        saturate=saturate,
    )


_JOINT_UNIT = {"_N_per_ms": "_Nm_per_rads", "_N_per_m": "_Nm_per_rad", "_Ns_per_m": "_Nms_per_rad", "_N": "_Nm"}


def _task_unit_dataclass(cls: type[_D], t: Table, kind: str) -> _D:
    """A baseline config whose field names carry Cartesian units; for a joint task the file uses
    the joint units (``_Nm_per_rad``, ``_Nms_per_rad``, ``_Nm``, ``_Nm_per_rads``)."""
    values: dict[str, Any] = {}
    for f in dataclasses.fields(cls):  # type: ignore[arg-type]  # cls is a dataclass (callers' contract)
        if f.name == "key":
            continue
        name = f.name
        suffix = next((s for s in _JOINT_UNIT if name.endswith(s)), None)
        file_key = name
        if suffix is not None and kind == "joint":
            file_key = name[: -len(suffix)] + _JOINT_UNIT[suffix]
            if t.has(name):
                raise ConfigError(f"{t.key(name)}: the robot's task is 'joint': use {t.key(file_key)}", key=t.key(name))
        elif suffix is not None and t.has(name[: -len(suffix)] + _JOINT_UNIT[suffix]):
            wrong = t.key(name[: -len(suffix)] + _JOINT_UNIT[suffix])
            raise ConfigError(f"{wrong}: the robot's task is {kind!r}: use {t.key(name)}", key=wrong)
        if t.has(file_key):
            values[name] = t.number(file_key, minimum=0.0)
    t.finish()
    return cls(**values, key=t.path)  # type: ignore[call-arg]  # the baseline configs have a key field


def _parse_push(t: Table, kind: str) -> Push:
    mag_key = t.task_key("magnitude", "force", kind)
    push = Push(
        t1_s=t.number("t1_s", required=True),
        t2_s=t.number("t2_s", required=True),
        ramp_s=t.number("ramp_s", 0.004, minimum=0.0, strict_min=True),
        magnitude=t.vector(mag_key, required=True, allow_scalar=True),
        key=t.path,
    )
    t.finish()
    return push


def _parse_human(t: Table, kind: str) -> HumanSection:
    hk = t.string("kind", "none", choices=HUMAN_KINDS)
    if hk == "none":
        t.finish()
        return HumanSection()
    if hk == "ramp_hold":
        push = _parse_push(t, kind)
        return HumanSection(kind=hk, pushes=(push,))
    if hk == "sinusoid":
        amp = t.vector(t.task_key("amplitude", "force", kind), required=True, allow_scalar=True)
        section = HumanSection(
            kind=hk,
            amplitude=amp,
            omega_rad_s=t.number("omega_rad_s", required=True),
            phase_rad=t.number("phase_rad", 0.0),
        )
        t.finish()
        return section
    if hk == "pushes":
        raw = t.raw("pushes")
        if not isinstance(raw, list) or not raw:
            raise ConfigError(
                "human.pushes must be an array of tables [[human.pushes]] with t1_s, t2_s, ...", key="human.pushes"
            )
        pushes = tuple(_parse_push(Table(p, f"human.pushes[{i}]"), kind) for i, p in enumerate(raw))
        t.finish()
        return HumanSection(kind=hk, pushes=pushes)
    if hk == "hand_pushes":
        hand_stiffness = t.number(
            t.task_key("stiffness", "stiffness", kind), required=True, minimum=0.0, strict_min=True
        )
        hand_damping = t.number(t.task_key("damping", "damping", kind), 0.0, minimum=0.0)
        hand_max_force = t.number(t.task_key("max_force", "force", kind), required=True, minimum=0.0, strict_min=True)
        raw = t.raw("pushes")
        if not isinstance(raw, list) or not raw:
            raise ConfigError(
                "human.pushes must be an array of tables [[human.pushes]] with t1_s, t2_s, ramp_s, "
                f"offset_{TASK_UNITS['length'][kind == 'joint']}",
                key="human.pushes",
            )
        hand_pushes: list[HandPush] = []
        for i, doc_i in enumerate(raw):
            pt = Table(doc_i, f"human.pushes[{i}]")
            hand_pushes.append(
                HandPush(
                    t1_s=pt.number("t1_s", required=True),
                    t2_s=pt.number("t2_s", required=True),
                    ramp_s=pt.number("ramp_s", 0.2, minimum=0.0, strict_min=True),
                    offset=pt.vector(pt.task_key("offset", "length", kind), required=True, allow_scalar=True),
                    key=pt.path,
                )
            )
            pt.finish()
        t.finish()
        return HumanSection(
            kind=hk,
            hand_pushes=tuple(hand_pushes),
            hand_stiffness=hand_stiffness,
            hand_damping=hand_damping,
            hand_max_force=hand_max_force,
        )
    obstacle = t.string("obstacle")
    t.used.add("kind")
    sub = Table({k: v for k, v in t.doc.items() if k not in ("kind", "obstacle")}, t.path)
    hand = dataclass_from_table(VirtualHandConfig, sub)
    t.used.update(sub.used)
    t.finish()
    return HumanSection(kind=hk, hand=hand, obstacle=obstacle)


def _parse_obstacle(t: Table, index: int) -> Obstacle:
    name = t.string("name", f"obstacle{index}")
    shape = t.string("shape", required=True, choices=sorted(SHAPES))
    values: dict[str, Any] = {
        "name": name,
        "shape": shape,
        "position_m": t.vector("position_m", required=True, size=3),
        "rpy_rad": t.vector("rpy_rad", (0.0, 0.0, 0.0), size=3),
        "appears_at_s": t.number("appears_at_s", 0.0, minimum=0.0),
        "disappears_at_s": t.number("disappears_at_s", math.inf, allow_inf=True),
    }
    for key in ("radius_m", "length_m"):
        if t.has(key):
            if key not in SHAPES[shape]:
                raise ConfigError(
                    f"{t.key(key)}: a {shape} has no {key}; it needs {list(SHAPES[shape])}", key=t.key(key)
                )
            values[key] = t.number(key, minimum=0.0, strict_min=True)
        elif key in SHAPES[shape]:
            raise ConfigError(f"{t.key(key)} is required for a {shape}", key=t.key(key))
    if t.has("size_m"):
        if shape != "box":
            raise ConfigError(
                f"{t.key('size_m')}: a {shape} has no size_m; it needs {list(SHAPES[shape])}", key=t.key("size_m")
            )
        values["size_m"] = t.vector("size_m", size=3)
    t.finish()
    return Obstacle(**values, key=t.path)


def _table_from_toml(text: str, where: str) -> dict[str, Any]:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{where}: not valid TOML: {exc}") from exc


def parse_scenario(
    doc: Mapping[str, Any], *, name: str = "scenario", base_dir: Path | str = ".", path: Path | None = None
) -> Scenario:
    """Validate a scenario document (the parsed TOML) into a :class:`Scenario`.

    Args:
        doc: The TOML document as a mapping.
        name: Default name (when the document has no ``name``).
        base_dir: Directory relative paths are resolved against.
        path: The file the document came from (for messages and :attr:`Scenario.path`).

    Raises:
        ConfigError: unknown key or bad value; the message names the dotted key.
    """
    base = Path(base_dir)
    top = Table(doc, "")
    scenario_name = top.string("name", name)
    description = top.string("description", "") or ""
    if not top.has("robot"):
        raise ConfigError("robot is required: a [robot] table with source = <robot name or URDF path>", key="robot")
    robot = _parse_robot(top.table("robot"), base)
    kind = robot.task_kind
    initial = _parse_initial(top.table("initial"), kind)
    if not top.has("trajectory"):
        raise ConfigError(
            "trajectory is required: a [trajectory] table with kind = circle | sinusoid | constant", key="trajectory"
        )
    trajectory = _parse_trajectory(top.table("trajectory"), kind)
    controller = _parse_controller(top.table("controller"), kind)
    human = _parse_human(top.table("human"), kind)
    raw_obstacles = top.raw("obstacles", [])
    if not isinstance(raw_obstacles, list):
        raise ConfigError("obstacles must be an array of tables [[obstacles]]", key="obstacles")
    obstacles = tuple(_parse_obstacle(Table(o, f"obstacles[{i}]"), i) for i, o in enumerate(raw_obstacles))
    sim_t = top.table("simulation")
    simulation = SimulationSection(
        duration_s=sim_t.number("duration_s", required=True, minimum=0.0, strict_min=True),
        control_rate_hz=sim_t.number("control_rate_hz", 1000.0, minimum=0.0, strict_min=True),
        plant_dt_s=sim_t.number("plant_dt_s", None, minimum=0.0, strict_min=True),  # None: stable_plant_step
        integrator=sim_t.string("integrator", "rk4", choices=INTEGRATORS),
        saturate_torque=sim_t.boolean("saturate_torque", False),
        allow_start_in_collision=sim_t.boolean("allow_start_in_collision", False),
    )
    sim_t.finish()
    noise_t = top.table("noise")
    noise = NoiseConfig(
        q_rad=noise_t.number("q_rad", 0.0, minimum=0.0),
        dq_rad_s=noise_t.number("dq_rad_s", 0.0, minimum=0.0),
        theta_rad=noise_t.number("theta_rad", 0.0, minimum=0.0),
        dtheta_rad_s=noise_t.number("dtheta_rad_s", 0.0, minimum=0.0),
        force_N=noise_t.number("force_N", 0.0, minimum=0.0),
        seed=noise_t.integer("seed", 0),
    )
    noise_t.finish()
    est_t = top.table("estimates")
    estimates = EstimatesSection(
        psi_q_fraction=est_t.number("psi_q_fraction", 1.0, minimum=0.0),
        psi_theta_fraction=est_t.number("psi_theta_fraction", 1.0, minimum=0.0),
        psi_q_wrong=est_t.string("psi_q_wrong", "all", choices=PSI_Q_WRONG),
        K_fraction=est_t.number("K_fraction", 1.0, minimum=0.0, strict_min=True),
    )
    est_t.finish()
    rep_t = top.table("report")
    report = ReportSection(
        path_tolerance=rep_t.number(
            rep_t.task_key("path_tolerance", "length", kind), 0.01, minimum=0.0, strict_min=True
        ),
        clearance_stride=rep_t.integer("clearance_stride", 10, minimum=1),
    )
    rep_t.finish()
    top.finish()
    return Scenario(
        name=scenario_name,
        description=description,
        robot=robot,
        initial=initial,
        trajectory=trajectory,
        controller=controller,
        human=human,
        obstacles=obstacles,
        simulation=simulation,
        noise=noise,
        estimates=estimates,
        report=report,
        path=path,
    )


def shipped_scenarios_dir() -> Path | None:
    """Directory of the shipped scenarios (``scenarios/`` of the source tree or the wheel)."""
    here = Path(__file__).resolve().parent.parent  # the sea_hri package
    for candidate in (here / "scenarios", here.parent / "scenarios"):
        if candidate.is_dir():
            return candidate
    return None


def list_shipped_scenarios() -> list[str]:
    """Names of the shipped scenario files."""
    directory = shipped_scenarios_dir()
    return sorted(p.stem for p in directory.glob("*.toml")) if directory else []


def resolve_scenario_path(source: str | Path) -> Path:
    """A scenario file path: ``source`` itself, or a shipped scenario of that name.

    Raises:
        ConfigError: no such file and no shipped scenario of that name.
    """
    path = Path(source)
    if path.is_file():
        return path
    directory = shipped_scenarios_dir()
    if directory is not None and not path.suffix and (directory / f"{source}.toml").is_file():
        return directory / f"{source}.toml"
    known = ", ".join(list_shipped_scenarios())
    raise ConfigError(f"scenario file {str(source)!r} not found (shipped scenarios: {known})")


def load_scenario(source: str | Path) -> Scenario:
    """Read and validate a scenario file (or a shipped scenario by name).

    Raises:
        ConfigError: missing file, invalid TOML, unknown key or bad value (message names the key).
    """
    path = resolve_scenario_path(source)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read: {exc}") from exc
    doc = _table_from_toml(text, str(path))
    try:
        return parse_scenario(doc, name=path.stem, base_dir=path.parent, path=path)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}", key=exc.key) from exc
