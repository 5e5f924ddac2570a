"""Robots driven by series elastic actuators: a URDF plus SEA parameters per joint.

A robot is loaded from one of:

* a shipped name (a ``robots/NAME.toml`` description: ``two_link``, ``one_joint``,
  ``panda``, ``ur5``, ...),
* an ``example-robot-data`` name (``panda``, ``ur5``, ...) when no shipped
  description of that name exists; SEA parameters must then be given,
* a path to a URDF file, or to a robot description ``.toml``.

SEA parameters per actuated joint (SI units; for a prismatic joint read N/m,
kg, N·s/m and N in place of the rotary units):

========================== ============================== =========================
key                        meaning                        symbol in the paper
========================== ============================== =========================
``stiffness_Nm_per_rad``   spring stiffness               ``K`` (> 0)
``rotor_inertia_kgm2``     rotor inertia at the joint     ``B`` (> 0)
``rotor_damping_Nms_per_rad`` rotor viscous friction      ``D_θ`` (≥ 0)
``link_damping_Nms_per_rad``  link-side viscous friction  ``D_q`` (≥ 0, default 0)
``torque_limit_Nm``        motor torque limit             (> 0, default ∞)
========================== ============================== =========================

They come from the URDF itself, as a ``<sea>`` element inside the standard
``<transmission>`` element of the joint::

    <transmission name="shoulder_trans">
      <type>transmission_interface/SimpleTransmission</type>
      <joint name="shoulder"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
      <actuator name="shoulder_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
      <sea stiffness="50" rotor_inertia="0.2" rotor_damping="1" link_damping="0.5" torque_limit="100"/>
    </transmission>

(attributes in the same SI units as the keys above), or from a TOML sidecar
beside the URDF (``NAME.sea.toml``, or any file passed as ``sea_file``)::

    [defaults]                      # every actuated joint
    stiffness_Nm_per_rad = 2000.0
    [joints.panda_joint1]           # one joint, by name
    rotor_inertia_kgm2 = 0.5

Precedence, per key and joint: sidecar ``[joints.NAME]`` > sidecar
``[defaults]`` > URDF ``<sea>`` > built-in default (only ``D_q`` and the torque
limit have one). A robot description ``.toml`` is a sidecar with a ``[robot]``
table naming the URDF (``urdf``, relative to the file) or the
``example_robot_data`` name, plus ``locked_joints``, ``task_frame``, ``task``,
``task_offset_m`` and ``q0_rad``.

Frames and tasks:

* ``locked_joints``: a list of joint names, each held at 0 (its nearest limit if 0 is outside
  them), or a table ``{name = value}`` holding each at its value [rad] (m for a prismatic
  joint), e.g. ``locked_joints = {panda_finger_joint1 = 0.04, panda_finger_joint2 = 0.04}``.
* A frame name that both a URDF link and a fixed joint carry (z1's ``gripperStator``) means
  the link's BODY frame: the fixed joint's frame is renamed ``NAME_joint`` in the model, so the
  name is unique for every consumer (plant, viewer, kinematics).
* ``task_offset_m = [x, y, z]``: the task point is offset from the task frame's origin by that
  vector in the frame's own axes [m]; the loader adds an operational frame
  ``FRAME_task_point`` on the same joint and makes it the task frame.
* A Cartesian task whose Jacobian has rank below its dimension at ``q0`` and at every one of a
  few random configurations (e.g. a frame on the joint axis, as the last frame of
  example-robot-data's ``double_pendulum``) is refused with an error naming the frame.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import example_robot_data as erd
import numpy as np
import pinocchio as pin
from example_robot_data.robots_loader import ROBOTS
from lxml import etree

from ..core.errors import RobotModelError, SEAParameterError
from .kinematics import check_task_rank, task_rank
from .robot import OPTIONAL_DEFAULTS, SEA_KEYS, SEAParameters, SEARobot, TaskSpec, check_joint_values, resolve_frame

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


_ROBOT_KEYS = {"urdf", "example_robot_data", "locked_joints", "task_frame", "task", "task_offset_m", "q0_rad", "name"}
#: Random configurations tried before a rank-deficient task is called structural.
_RANK_SAMPLES = 5


def shipped_robots_dir() -> Path:
    """Directory of the shipped robot descriptions (``robots/`` of the source tree or wheel)."""
    here = Path(__file__).resolve().parent.parent  # the sea_hri package
    for candidate in (here / "robots", here.parent / "robots"):
        if candidate.is_dir():
            return candidate
    raise RobotModelError(f"the shipped robots/ directory was not found next to {here}")


def _read_toml(path: Path) -> dict[str, Any]:
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError as exc:
        raise RobotModelError(f"{path}: file not found") from exc
    except tomllib.TOMLDecodeError as exc:
        raise RobotModelError(f"{path}: malformed TOML: {exc}") from exc


def _parse_urdf(path: Path) -> tuple[Any, dict[str, dict[str, float]]]:
    """Parse a URDF strictly; return its yourdfpy model and the ``<sea>`` values per joint."""
    import yourdfpy  # here, not at the top: it adds ~1.2 s to `import sea_hri` (only loading a robot needs it)

    if not path.is_file():
        raise RobotModelError(f"{path}: URDF file not found")
    try:
        root = etree.parse(str(path), parser=etree.XMLParser(remove_blank_text=True)).getroot()
    except etree.XMLSyntaxError as exc:
        raise RobotModelError(f"{path}: malformed URDF (XML error at line {exc.lineno}): {exc.msg}") from exc
    if root.tag != "robot":
        raise RobotModelError(f"{path}: malformed URDF: root element is <{root.tag}>, expected <robot>")
    sea_values: dict[str, dict[str, float]] = {}
    attr_to_field = {attr: fld for attr, fld in SEA_KEYS.values()}
    for trans in root.findall("transmission"):
        sea = trans.find("sea")
        if sea is None:
            continue
        joints = [j.get("name") for j in trans.findall("joint")]
        if len(joints) != 1:
            raise SEAParameterError(
                f"{path}: line {trans.sourceline}: transmission {trans.get('name')!r} with <sea> "
                f"must name exactly one joint, names {joints}"
            )
        values: dict[str, float] = {}
        for attr, text in sea.attrib.items():
            if attr not in attr_to_field:
                raise SEAParameterError(
                    f"{path}: line {sea.sourceline}: joint {joints[0]!r}: unknown <sea> attribute "
                    f"{attr!r}; known: {sorted(attr_to_field)}"
                )
            try:
                values[attr_to_field[attr]] = float(text)
            except ValueError as exc:
                raise SEAParameterError(
                    f"{path}: line {sea.sourceline}: joint {joints[0]!r}: <sea {attr}={text!r}> is not a number"
                ) from exc
        sea_values[joints[0]] = values
    for comment in root.xpath("//comment()"):
        parent = comment.getparent()
        if parent is not None:
            parent.remove(comment)
    try:
        urdf = yourdfpy.URDF(
            robot=yourdfpy.URDF._parse_robot(xml_element=root), build_scene_graph=False, load_meshes=False
        )
    except Exception as exc:  # yourdfpy raises assorted errors on bad structure
        raise RobotModelError(f"{path}: malformed URDF: {exc}") from exc
    joint_names = {j.name for j in urdf.robot.joints}
    for joint in sea_values:
        if joint not in joint_names:
            raise SEAParameterError(f"{path}: <transmission> <sea> names joint {joint!r}, which does not exist")
    return urdf, sea_values


def _sidecar_values(doc: Mapping[str, Any], path: Path) -> tuple[dict[str, float], dict[str, dict[str, float]]]:
    """``([defaults], [joints.NAME])`` of a sidecar, keys mapped to field names."""

    def convert(table: Any, where: str) -> dict[str, float]:
        if not isinstance(table, Mapping):
            raise SEAParameterError(f"{path}: [{where}] must be a table")
        out: dict[str, float] = {}
        for key, value in table.items():
            if key not in SEA_KEYS:
                raise SEAParameterError(f"{path}: [{where}]: unknown key {key!r}; known: {sorted(SEA_KEYS)}")
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise SEAParameterError(f"{path}: [{where}] {key} = {value!r} is not a number")
            out[SEA_KEYS[key][1]] = float(value)
        return out

    for key in doc:
        if key not in ("defaults", "joints", "robot"):
            raise SEAParameterError(f"{path}: unknown table [{key}]; known: [robot], [defaults], [joints.NAME]")
    defaults = convert(doc.get("defaults", {}), "defaults")
    joints_doc = doc.get("joints", {})
    if not isinstance(joints_doc, Mapping):
        raise SEAParameterError(f"{path}: [joints] must hold one table per joint")
    joints = {name: convert(table, f"joints.{name}") for name, table in joints_doc.items()}
    return defaults, joints


def _example_robot_data_urdf(name: str) -> tuple[Path, tuple[str, ...]]:
    """The URDF of an example-robot-data robot and the package directory its meshes resolve under."""
    if name not in ROBOTS:
        raise RobotModelError(
            f"unknown robot {name!r}: not a shipped robot ({', '.join(list_shipped_robots())}), "
            "not an example-robot-data name, not a file",
            path=name,
        )
    loader = ROBOTS[name]
    robots = Path(erd.getModelPath(loader.path)).resolve()  # .../share/example-robot-data/robots
    urdf = robots / loader.path / loader.urdf_subpath / loader.urdf_filename
    return urdf, (str(robots.parent.parent),)  # package://example-robot-data/... resolves under share/


def list_shipped_robots() -> list[str]:
    """Names of the robot descriptions shipped in ``robots/``."""
    try:
        return sorted(p.stem for p in shipped_robots_dir().glob("*.toml") if not p.name.endswith(".sea.toml"))
    except RobotModelError:
        return []


def list_example_robot_data() -> list[str]:
    """Names known to example-robot-data (not all are fixed-base arms)."""
    return sorted(ROBOTS)


def load_robot(
    source: str | Path,
    *,
    sea_file: str | Path | None = None,
    sea_overrides: Mapping[str, Mapping[str, float]] | None = None,
    locked_joints: Sequence[str] | Mapping[str, float | None] | None = None,
    task_frame: str | None = None,
    task: str | None = None,
    q0: Sequence[float] | None = None,
    task_offset_m: Sequence[float] | None = None,
) -> SEARobot:
    """Load an SEA robot.

    Args:
        source: Shipped robot name, example-robot-data name, URDF path or robot ``.toml`` path.
        sea_file: A TOML sidecar with SEA parameters (wins over the URDF and the description).
        sea_overrides: ``{"defaults" | joint_name: {toml_key: value}}``, applied last.
        locked_joints: Joints to lock (e.g. a gripper): names (held at 0, or the nearest limit)
            or ``{name: value}`` [rad] (m for prismatic joints), see the module docstring.
        task_frame: Name of the task frame (default: description's, else the last frame).
        task: Task kind (``position``, ``xy``, ``xz``, ``yz``, ``joint``).
        q0: Initial joint coordinates of the *unlocked* joints [rad].
        task_offset_m: Task point in the task frame's axes [m] (3,) (default: description's,
            else the frame origin).

    Raises:
        RobotModelError: unknown robot, malformed URDF or TOML, missing or ambiguous frame,
            unknown joint, a locked value outside the joint's limits, a Cartesian task whose
            Jacobian is rank-deficient at ``q0`` and at random configurations.
        SEAParameterError: a joint without SEA parameters, non-physical values, unknown joints.
    """
    located = _locate(source, sea_file)
    robot_doc = located.description.get("robot", {})
    urdf_path = located.urdf_path
    urdf, urdf_sea = _parse_urdf(urdf_path)
    locked = _locked_values(locked_joints if locked_joints is not None else robot_doc.get("locked_joints", []), located)
    model, collision_model, visual_model = _build_models(urdf_path, located.package_dirs, locked)
    _rename_fixed_joint_frames(model)
    joint_names = tuple(model.names[1:])
    layers = _sea_layers(located, sea_overrides, joint_names)
    sea = _sea_parameters(joint_names, urdf_path, urdf_sea, layers)

    kind = task or robot_doc.get("task", "position")
    frame = task_frame or robot_doc.get("task_frame") or model.frames[len(model.frames) - 1].name
    offset = task_offset_m if task_offset_m is not None else robot_doc.get("task_offset_m")
    if offset is not None and kind != "joint":
        frame = _add_task_point(model, frame, offset, urdf_path)
    q_init = q0 if q0 is not None else robot_doc.get("q0_rad")
    if q_init is None:
        q_init = np.zeros(model.nv)
    robot = SEARobot(
        name=located.name,
        model=model,
        visual_model=visual_model,
        collision_model=collision_model,
        sea=sea,
        task=TaskSpec(frame=frame, kind=kind),
        q0=np.asarray(q_init, dtype=float),
        urdf_path=urdf_path,
        package_dirs=located.package_dirs,
    )
    _check_structural_rank(robot)
    return robot


def _locked_values(spec: Any, located: _Located) -> dict[str, float | None]:
    """``{joint: value or None}`` from a list of names or a ``{name: value}`` table."""
    where = located.description_path or located.urdf_path
    if isinstance(spec, Mapping):
        out: dict[str, float | None] = {}
        for joint, value in spec.items():
            if value is None:
                out[str(joint)] = None
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
                raise RobotModelError(
                    f"{where}: locked joint {joint!r}: value {value!r} must be a finite number [rad or m]",
                    path=str(where),
                    joint=str(joint),
                )
            out[str(joint)] = float(value)
        return out
    if isinstance(spec, (str, bytes)) or not isinstance(spec, Sequence) or not all(isinstance(j, str) for j in spec):
        raise RobotModelError(
            f"{where}: locked_joints must be a list of joint names or a table {{name = value}}, got {spec!r}",
            path=str(where),
        )
    return {j: None for j in spec}


def _rename_fixed_joint_frames(model: pin.Model) -> None:
    """Where a BODY frame and FIXED_JOINT frames share a name, rename the latter ``NAME_joint``
    (``NAME_joint_2``, ... if taken): the name then means the link everywhere."""
    by_name: dict[str, list[int]] = {}
    for i, f in enumerate(model.frames):
        by_name.setdefault(f.name, []).append(i)
    taken = set(by_name)
    for name, ids in by_name.items():
        if len(ids) < 2:
            continue
        types = [model.frames[i].type for i in ids]
        if types.count(pin.FrameType.BODY) != 1:
            continue
        fixed = [i for i, t in zip(ids, types) if t == pin.FrameType.FIXED_JOINT]
        if len(fixed) != len(ids) - 1:
            continue  # other kinds share the name too: resolve_frame reports it if it is used
        for i in fixed:
            new, k = f"{name}_joint", 2
            while new in taken:
                new, k = f"{name}_joint_{k}", k + 1
            taken.add(new)
            model.frames[i].name = new


def _add_task_point(model: pin.Model, frame: str, offset: Any, urdf_path: Path) -> str:
    """Add the operational frame ``FRAME_task_point`` at ``offset`` [m] in ``frame``'s axes; its name."""
    arr = np.asarray(offset, dtype=float).reshape(-1) if isinstance(offset, (list, tuple, np.ndarray)) else None
    if arr is None or arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise RobotModelError(
            f"{urdf_path}: task_offset_m = {offset!r} must be 3 finite numbers [m]", path=str(urdf_path)
        )
    parent_id = resolve_frame(model, frame, str(urdf_path), "task frame")
    parent = model.frames[parent_id]
    name = f"{frame}_task_point"
    if model.existFrame(name):
        raise RobotModelError(f"{urdf_path}: frame {name!r} exists already", path=str(urdf_path))
    placement = parent.placement * pin.SE3(np.eye(3), arr)
    model.addFrame(pin.Frame(name, parent.parentJoint, parent_id, placement, pin.FrameType.OP_FRAME))
    return name


def _check_structural_rank(robot: SEARobot) -> None:
    """Refuse a Cartesian task that is rank-deficient at ``q0`` and at random configurations."""
    if robot.task.kind == "joint" or task_rank(robot, robot.q0) >= robot.m:
        return
    rng = np.random.default_rng(0)
    if any(task_rank(robot, robot.random_coordinates(rng)) >= robot.m for _ in range(_RANK_SAMPLES)):
        return  # q0 is a singular configuration; the scenario's start is checked where it is chosen
    check_task_rank(robot, robot.q0, f"{robot.urdf_path}: at q0 and at {_RANK_SAMPLES} random configurations")


@dataclass(frozen=True)
class _Located:
    """Where a robot's files are (:func:`_locate`).

    Attributes:
        name: The robot's name.
        urdf_path: Its URDF.
        package_dirs: Directories ``package://`` URIs of its meshes resolve under.
        description: The robot description ``.toml`` (``{}`` without one).
        description_path: Its path (``None`` without one).
        sea_file: The SEA sidecar in effect (given, or ``NAME.sea.toml`` beside a URDF).
    """

    name: str
    urdf_path: Path
    package_dirs: tuple[str, ...]
    description: dict[str, Any]
    description_path: Path | None
    sea_file: str | Path | None


def _locate(source: str | Path, sea_file: str | Path | None) -> _Located:
    """The files of ``source``: a robot description (shipped name or ``.toml`` path), a URDF path,
    or an example-robot-data name, in that order."""
    description: dict[str, Any] = {}
    description_path: Path | None = None
    src = Path(source)
    name = src.stem
    package_dirs: tuple[str, ...] = ()
    if src.suffix == ".toml" or (
        not src.suffix and (shipped_robots_dir() / f"{source}.toml").is_file() and not src.exists()
    ):
        description_path = src if src.suffix == ".toml" else shipped_robots_dir() / f"{source}.toml"
        description = _read_toml(description_path)
        robot_doc = description.get("robot", {})
        unknown = set(robot_doc) - _ROBOT_KEYS
        if unknown:
            raise RobotModelError(
                f"{description_path}: [robot]: unknown keys {sorted(unknown)}; known: {sorted(_ROBOT_KEYS)}",
                path=str(description_path),
            )
        name = robot_doc.get("name", description_path.stem)
        if "urdf" in robot_doc:
            urdf_path = (description_path.parent / robot_doc["urdf"]).resolve()
            package_dirs = (str(urdf_path.parent),)
        elif "example_robot_data" in robot_doc:
            urdf_path, package_dirs = _example_robot_data_urdf(robot_doc["example_robot_data"])
        else:
            raise RobotModelError(
                f"{description_path}: [robot] needs 'urdf' or 'example_robot_data'", path=str(description_path)
            )
    elif src.suffix == ".urdf" or src.is_file():
        urdf_path = src.resolve()
        package_dirs = (str(urdf_path.parent),)
        sidecar = urdf_path.with_suffix(".sea.toml")
        if sea_file is None and sidecar.is_file():
            sea_file = sidecar
    else:
        urdf_path, package_dirs = _example_robot_data_urdf(str(source))
    return _Located(name, urdf_path, package_dirs, description, description_path, sea_file)


def _build_models(
    urdf_path: Path, package_dirs: tuple[str, ...], locked: Mapping[str, float | None]
) -> tuple[pin.Model, pin.GeometryModel, pin.GeometryModel]:
    """Pinocchio's ``(model, collision model, visual model)``, the ``locked`` joints (gripper
    fingers, mimic joints) held at their value (``None``: 0, or the nearest limit)."""
    try:
        model, collision_model, visual_model = pin.buildModelsFromUrdf(str(urdf_path), list(package_dirs))
    except Exception as exc:
        raise RobotModelError(f"{urdf_path}: Pinocchio cannot build the model: {exc}", path=str(urdf_path)) from exc
    for joint in locked:
        if not model.existJointName(joint):
            raise RobotModelError(
                f"{urdf_path}: joint to lock {joint!r} does not exist; joints: {list(model.names[1:])}",
                path=str(urdf_path),
                joint=joint,
            )
    if locked:
        lock_ids = [model.getJointId(j) for j in locked]
        q_ref = pin.neutral(model)
        for joint, jid in zip(locked, lock_ids):
            _set_locked_value(model, q_ref, joint, jid, locked[joint], urdf_path)
        model, (visual_model, collision_model) = pin.buildReducedModel(
            model, [visual_model, collision_model], lock_ids, q_ref
        )
    return model, collision_model, visual_model


def _set_locked_value(
    model: pin.Model, q_ref: np.ndarray, joint: str, jid: int, value: float | None, urdf_path: Path
) -> None:
    """Write the held value of one locked joint into the Pinocchio configuration ``q_ref``."""
    j = model.joints[jid]
    iq = j.idx_q
    if j.nq == 2 and j.nv == 1:  # continuous: (cos, sin)
        angle = 0.0 if value is None else value
        q_ref[iq : iq + 2] = (np.cos(angle), np.sin(angle))
        return
    if j.nq != 1:
        if value is not None:
            raise RobotModelError(
                f"{urdf_path}: locked joint {joint!r} has {j.nq} coordinates: it takes no value",
                path=str(urdf_path),
                joint=joint,
            )
        return  # held at its neutral configuration
    lo, hi = float(model.lowerPositionLimit[iq]), float(model.upperPositionLimit[iq])
    if value is None:
        q_ref[iq] = min(max(0.0, lo), hi) if lo <= hi else 0.0
        return
    if not (lo - 1e-12 <= value <= hi + 1e-12):
        raise RobotModelError(
            f"{urdf_path}: locked joint {joint!r}: value {value!r} is outside its limits [{lo}, {hi}]",
            path=str(urdf_path),
            joint=joint,
        )
    q_ref[iq] = value


_Layer = tuple[str, dict[str, float], dict[str, dict[str, float]]]


def _sea_layers(
    located: _Located, sea_overrides: Mapping[str, Mapping[str, float]] | None, joint_names: Sequence[str]
) -> list[_Layer]:
    """The SEA parameter sources after the URDF's ``<sea>``, later wins: the description, the
    sidecar file, the overrides; each ``(where, [defaults], [joints.NAME])``, field names as keys.

    Raises:
        SEAParameterError: a source names a joint that is not an actuated joint.
    """
    layers: list[_Layer] = []
    if located.description_path is not None:
        layers.append((str(located.description_path), *_sidecar_values(located.description, located.description_path)))
    if located.sea_file is not None:
        sea_path = Path(located.sea_file)
        layers.append((str(sea_path), *_sidecar_values(_read_toml(sea_path), sea_path)))
    if sea_overrides:
        overrides = {k: v for k, v in sea_overrides.items()}
        defaults = overrides.pop("defaults", {})
        layers.append(
            ("sea_overrides", *_sidecar_values({"defaults": defaults, "joints": overrides}, Path("sea_overrides")))
        )
    for where, _, per_joint in layers:
        for joint in per_joint:
            if joint not in joint_names:
                raise SEAParameterError(
                    f"{where}: SEA parameters for joint {joint!r}, which is not an actuated joint of "
                    f"{located.urdf_path.name}; actuated joints: {list(joint_names)}",
                    path=where,
                    joint=joint,
                )
    return layers


def _sea_parameters(
    joint_names: Sequence[str], urdf_path: Path, urdf_sea: Mapping[str, Mapping[str, float]], layers: Sequence[_Layer]
) -> SEAParameters:
    """The SEA parameters per joint (SI): built-in defaults, URDF ``<sea>``, then ``layers``.

    Raises:
        SEAParameterError: a joint without ``K``, ``B`` or ``D_θ``, or a non-physical value.
    """
    values: dict[str, list[float]] = {k: [] for k in ("K", "B", "D_theta", "D_q", "tau_max")}
    for joint in joint_names:
        merged: dict[str, float] = dict(OPTIONAL_DEFAULTS)
        merged.update(urdf_sea.get(joint, {}))
        for _, defaults, per_joint in layers:
            merged.update(defaults)
            merged.update(per_joint.get(joint, {}))
        for fld, (toml_key, (attr, _)) in zip(("K", "B", "D_theta"), list(SEA_KEYS.items())[:3]):
            if fld not in merged:
                raise SEAParameterError(
                    f"{urdf_path}: joint {joint!r} has no SEA {toml_key.split('_')[0]} ({toml_key}): give it in "
                    f"a <transmission><sea {attr}=.../></transmission> of the URDF or in a sidecar "
                    f"[joints.{joint}] / [defaults] table",
                    path=str(urdf_path),
                    joint=joint,
                )
        check_joint_values(joint, merged, where=str(urdf_path))
        for key in values:
            values[key].append(merged[key])
    return SEAParameters(tuple(joint_names), **{k: np.array(v) for k, v in values.items()})
