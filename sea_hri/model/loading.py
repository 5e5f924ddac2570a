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
``example_robot_data`` name, plus ``locked_joints``, ``task_frame``, ``task``
and ``q0_rad``.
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
from .robot import OPTIONAL_DEFAULTS, SEA_KEYS, SEAParameters, SEARobot, TaskSpec, check_joint_values

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


_ROBOT_KEYS = {"urdf", "example_robot_data", "locked_joints", "task_frame", "task", "q0_rad", "name"}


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
    locked_joints: Sequence[str] | None = None,
    task_frame: str | None = None,
    task: str | None = None,
    q0: Sequence[float] | None = None,
) -> SEARobot:
    """Load an SEA robot.

    Args:
        source: Shipped robot name, example-robot-data name, URDF path or robot ``.toml`` path.
        sea_file: A TOML sidecar with SEA parameters (wins over the URDF and the description).
        sea_overrides: ``{"defaults" | joint_name: {toml_key: value}}``, applied last.
        locked_joints: Joint names to lock at their ``q0`` value (e.g. a gripper).
        task_frame: Name of the task frame (default: description's, else the last frame).
        task: Task kind (``position``, ``xy``, ``xz``, ``yz``, ``joint``).
        q0: Initial joint coordinates of the *unlocked* joints [rad].

    Raises:
        RobotModelError: unknown robot, malformed URDF or TOML, missing frame or joint.
        SEAParameterError: a joint without SEA parameters, non-physical values, unknown joints.
    """
    located = _locate(source, sea_file)
    robot_doc = located.description.get("robot", {})
    urdf_path = located.urdf_path
    urdf, urdf_sea = _parse_urdf(urdf_path)
    locked = list(locked_joints if locked_joints is not None else robot_doc.get("locked_joints", []))
    model, collision_model, visual_model = _build_models(urdf_path, located.package_dirs, locked)
    joint_names = tuple(model.names[1:])
    layers = _sea_layers(located, sea_overrides, joint_names)
    sea = _sea_parameters(joint_names, urdf_path, urdf_sea, layers)

    kind = task or robot_doc.get("task", "position")
    frame = task_frame or robot_doc.get("task_frame") or model.frames[len(model.frames) - 1].name
    q_init = q0 if q0 is not None else robot_doc.get("q0_rad")
    if q_init is None:
        q_init = np.zeros(model.nv)
    return SEARobot(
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
    urdf_path: Path, package_dirs: tuple[str, ...], locked: Sequence[str]
) -> tuple[pin.Model, pin.GeometryModel, pin.GeometryModel]:
    """Pinocchio's ``(model, collision model, visual model)``, the ``locked`` joints (gripper
    fingers, mimic joints) locked at their neutral value."""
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
        model, (visual_model, collision_model) = pin.buildReducedModel(
            model, [visual_model, collision_model], lock_ids, q_ref
        )
    return model, collision_model, visual_model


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
