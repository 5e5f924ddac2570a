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

import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import pinocchio as pin

from .errors import RobotModelError, SEAParameterError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: SEA parameter keys: TOML key -> (URDF ``<sea>`` attribute, field name).
SEA_KEYS: dict[str, tuple[str, str]] = {
    "stiffness_Nm_per_rad": ("stiffness", "K"),
    "rotor_inertia_kgm2": ("rotor_inertia", "B"),
    "rotor_damping_Nms_per_rad": ("rotor_damping", "D_theta"),
    "link_damping_Nms_per_rad": ("link_damping", "D_q"),
    "torque_limit_Nm": ("torque_limit", "tau_max"),
}
_OPTIONAL_DEFAULTS = {"D_q": 0.0, "tau_max": math.inf}
#: Task kinds and the rows of the frame position they keep (``joint``: x = q).
TASK_KINDS: dict[str, tuple[int, ...] | None] = {
    "position": (0, 1, 2),
    "xy": (0, 1),
    "xz": (0, 2),
    "yz": (1, 2),
    "joint": None,
}
_ROBOT_KEYS = {"urdf", "example_robot_data", "locked_joints", "task_frame", "task", "q0_rad", "name"}


def shipped_robots_dir() -> Path:
    """Directory of the shipped robot descriptions (``robots/`` of the source tree or wheel)."""
    here = Path(__file__).resolve().parent
    for candidate in (here / "robots", here.parent / "robots"):
        if candidate.is_dir():
            return candidate
    raise RobotModelError(f"the shipped robots/ directory was not found next to {here}")


def _readonly(values: Sequence[float]) -> np.ndarray:
    array = np.array(values, dtype=float)
    array.setflags(write=False)
    return array


@dataclass(frozen=True)
class SEAParameters:
    """SEA parameters of all actuated joints, in joint order; arrays of shape ``(n,)``.

    Attributes:
        joint_names: Names of the actuated joints.
        K: Spring stiffness [N·m/rad], > 0.
        B: Rotor inertia reflected to the joint [kg·m²], > 0.
        D_theta: Rotor viscous friction [N·m·s/rad], ≥ 0.
        D_q: Link-side viscous friction [N·m·s/rad], ≥ 0.
        tau_max: Motor torque limit [N·m], > 0 (``inf`` for none).
    """

    joint_names: tuple[str, ...]
    K: np.ndarray
    B: np.ndarray
    D_theta: np.ndarray
    D_q: np.ndarray
    tau_max: np.ndarray

    def __post_init__(self) -> None:
        n = len(self.joint_names)
        for name in ("K", "B", "D_theta", "D_q", "tau_max"):
            value = _readonly(np.atleast_1d(getattr(self, name)))
            if value.shape != (n,):
                raise SEAParameterError(f"SEA parameter {name} has shape {value.shape}, expected ({n},)")
            object.__setattr__(self, name, value)
        for i, joint in enumerate(self.joint_names):
            _check_joint_values(
                joint,
                {"K": self.K[i], "B": self.B[i], "D_theta": self.D_theta[i], "D_q": self.D_q[i],
                 "tau_max": self.tau_max[i]},
                where="SEAParameters",
            )

    @property
    def n(self) -> int:
        """Number of actuated joints."""
        return len(self.joint_names)

    def replace(self, **arrays: Any) -> "SEAParameters":
        """Return a copy with some parameter arrays replaced (validated again)."""
        values = {k: getattr(self, k) for k in ("K", "B", "D_theta", "D_q", "tau_max")}
        for key, value in arrays.items():
            if key not in values:
                raise SEAParameterError(f"unknown SEA parameter {key!r}; known: {sorted(values)}")
            values[key] = np.broadcast_to(np.asarray(value, dtype=float), (self.n,))
        return SEAParameters(self.joint_names, **values)


def _check_joint_values(joint: str, values: Mapping[str, float], where: str) -> None:
    rules = {
        "K": ("stiffness", lambda v: v > 0, "must be > 0"),
        "B": ("rotor inertia", lambda v: v > 0, "must be > 0"),
        "D_theta": ("rotor damping", lambda v: v >= 0, "must be >= 0"),
        "D_q": ("link damping", lambda v: v >= 0, "must be >= 0"),
        "tau_max": ("torque limit", lambda v: v > 0, "must be > 0"),
    }
    for key, value in values.items():
        label, ok, rule = rules[key]
        if not (isinstance(value, (int, float, np.floating)) and not math.isnan(value) and ok(value)):
            raise SEAParameterError(f"{where}: joint {joint!r}: {label} {value!r} {rule}")


@dataclass(frozen=True)
class TaskSpec:
    """The task coordinates ``x = Γ(q)`` (1).

    Attributes:
        frame: Name of the Pinocchio frame whose origin is controlled (ignored for ``joint``).
        kind: ``position`` (3-D, m), ``xy``/``xz``/``yz`` (planar, m), or ``joint`` (x = q).
    """

    frame: str
    kind: str = "position"

    def __post_init__(self) -> None:
        if self.kind not in TASK_KINDS:
            raise RobotModelError(f"unknown task kind {self.kind!r}; known: {sorted(TASK_KINDS)}")


@dataclass
class SEARobot:
    """A rigid multibody model (Pinocchio) with an SEA on every actuated joint.

    Every actuated joint has one degree of freedom, so ``n = model.nv``.
    Joint vectors (``q``, ``θ``, torques) are ``(n,)`` arrays of joint
    *coordinates* in radians (metres for prismatic joints); a continuous joint
    is one angle, mapped to Pinocchio's (cos, sin) pair by :meth:`configuration`.

    Attributes:
        name: Robot name.
        model: Pinocchio model (locked joints removed).
        visual_model: Visual geometry model (may be empty).
        collision_model: Collision geometry model (may be empty).
        sea: SEA parameters of the actuated joints.
        task: Task specification.
        q0: Default initial joint coordinates [rad], shape ``(n,)``.
        urdf_path: The URDF the model came from.
        package_dirs: Directories used to resolve ``package://`` URIs.
    """

    name: str
    model: pin.Model
    visual_model: pin.GeometryModel
    collision_model: pin.GeometryModel
    sea: SEAParameters
    task: TaskSpec
    q0: np.ndarray
    urdf_path: Path
    package_dirs: tuple[str, ...] = ()
    data: pin.Data = field(init=False, repr=False)
    _continuous: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self.data = self.model.createData()
        idx_q, idx_v, continuous = [], [], []
        for j in range(1, self.model.njoints):
            joint = self.model.joints[j]
            if joint.nv != 1:
                raise RobotModelError(
                    f"{self.urdf_path}: joint {self.model.names[j]!r} has {joint.nv} degrees of freedom; "
                    "an SEA drives one: lock it or use a 1-DoF joint"
                )
            idx_q.append(joint.idx_q)
            idx_v.append(joint.idx_v)
            continuous.append(joint.nq == 2)
        if idx_v != list(range(self.model.nv)):  # pragma: no cover - Pinocchio orders them
            raise RobotModelError("joint velocity indices are not in tree order")
        self._continuous = np.array(continuous, dtype=bool)
        self._idx_q = np.array(idx_q, dtype=int)
        self.q0 = _readonly(np.asarray(self.q0, dtype=float).reshape(-1))
        if self.q0.shape != (self.n,):
            raise RobotModelError(f"{self.name}: q0 has shape {self.q0.shape}, expected ({self.n},)")
        if self.task.kind != "joint" and not self.model.existFrame(self.task.frame):
            frames = [f.name for f in self.model.frames]
            raise RobotModelError(
                f"{self.urdf_path}: task frame {self.task.frame!r} does not exist; frames: {frames}"
            )

    # -- sizes ---------------------------------------------------------------------------------
    @property
    def n(self) -> int:
        """Number of actuated joints (= ``model.nv``)."""
        return self.model.nv

    @property
    def m(self) -> int:
        """Task dimension."""
        rows = TASK_KINDS[self.task.kind]
        return self.n if rows is None else len(rows)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Actuated joint names in the order of every joint vector."""
        return tuple(self.model.names[1:])

    @property
    def has_continuous_joints(self) -> bool:
        """Whether some joint is continuous (``nq ≠ nv``)."""
        return bool(self._continuous.any())

    # -- coordinates -------------------------------------------------------------------------------
    def configuration(self, q: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Pinocchio configuration vector (``nq``,) of the joint coordinates ``q`` (``n``,) [rad].

        Without continuous joints this is ``q`` itself (no copy unless ``out`` is given).
        """
        if not self.has_continuous_joints:
            if out is None:
                return q
            out[:] = q
            return out
        if out is None:
            out = np.empty(self.model.nq)
        for i, (iq, cont) in enumerate(zip(self._idx_q, self._continuous)):
            if cont:
                out[iq] = math.cos(q[i])
                out[iq + 1] = math.sin(q[i])
            else:
                out[iq] = q[i]
        return out

    def coordinates(self, q_pin: np.ndarray) -> np.ndarray:
        """Joint coordinates (``n``,) [rad] of a Pinocchio configuration (``nq``,)."""
        if not self.has_continuous_joints:
            return np.array(q_pin, dtype=float)
        q = np.empty(self.n)
        for i, (iq, cont) in enumerate(zip(self._idx_q, self._continuous)):
            q[i] = math.atan2(q_pin[iq + 1], q_pin[iq]) if cont else q_pin[iq]
        return q

    @property
    def lower_limits(self) -> np.ndarray:
        """Lower joint limits [rad] (``-inf`` for continuous or unlimited joints)."""
        return self._limits(self.model.lowerPositionLimit, -np.inf)

    @property
    def upper_limits(self) -> np.ndarray:
        """Upper joint limits [rad] (``+inf`` for continuous or unlimited joints)."""
        return self._limits(self.model.upperPositionLimit, np.inf)

    def _limits(self, raw: np.ndarray, unlimited: float) -> np.ndarray:
        out = np.full(self.n, unlimited)
        for i, (iq, cont) in enumerate(zip(self._idx_q, self._continuous)):
            lo, hi = self.model.lowerPositionLimit[iq], self.model.upperPositionLimit[iq]
            if not cont and np.isfinite(raw[iq]) and hi > lo:
                out[i] = raw[iq]
        return out

    def random_coordinates(self, rng: np.random.Generator) -> np.ndarray:
        """Random joint coordinates [rad], uniform within limits (±π where unlimited)."""
        lo = np.where(np.isfinite(self.lower_limits), self.lower_limits, -np.pi)
        hi = np.where(np.isfinite(self.upper_limits), self.upper_limits, np.pi)
        return rng.uniform(lo, hi)

    # -- dynamics helpers ---------------------------------------------------------------------------
    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Generalized gravity ``g(q)`` [N·m] of the true model (a copy)."""
        return pin.computeGeneralizedGravity(self.model, self.data, self.configuration(q)).copy()

    def static_equilibrium_theta(self, q: np.ndarray) -> np.ndarray:
        """Motor positions that hold the arm still at ``q``: ``θ = q + K⁻¹ g(q)`` [rad]."""
        return np.asarray(q, dtype=float) + self.gravity(q) / self.sea.K

    def with_sea(self, sea: SEAParameters) -> "SEARobot":
        """A copy of this robot with other SEA parameters (same model objects)."""
        return SEARobot(self.name, self.model, self.visual_model, self.collision_model, sea,
                        self.task, self.q0, self.urdf_path, self.package_dirs)

    def with_task(self, task: TaskSpec) -> "SEARobot":
        """A copy of this robot with another task."""
        return SEARobot(self.name, self.model, self.visual_model, self.collision_model, self.sea,
                        task, self.q0, self.urdf_path, self.package_dirs)


# ---------------------------------------------------------------------------------------------
# loading
# ---------------------------------------------------------------------------------------------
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
    from lxml import etree
    import yourdfpy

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
        urdf = yourdfpy.URDF(robot=yourdfpy.URDF._parse_robot(xml_element=root),
                             build_scene_graph=False, load_meshes=False)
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
    try:
        import example_robot_data as erd
        from example_robot_data.robots_loader import ROBOTS
    except ImportError as exc:  # pragma: no cover - a declared dependency
        raise RobotModelError("example-robot-data-loaders is not installed") from exc
    if name not in ROBOTS:
        raise RobotModelError(
            f"unknown robot {name!r}: not a shipped robot ({', '.join(list_shipped_robots())}), "
            "not an example-robot-data name, not a file"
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
    try:
        from example_robot_data.robots_loader import ROBOTS
    except ImportError:  # pragma: no cover
        return []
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
    description: dict[str, Any] = {}
    description_path: Path | None = None
    src = Path(source)
    name = src.stem
    package_dirs: tuple[str, ...] = ()
    if src.suffix == ".toml" or (not src.suffix and (shipped_robots_dir() / f"{source}.toml").is_file()
                                 and not src.exists()):
        description_path = src if src.suffix == ".toml" else shipped_robots_dir() / f"{source}.toml"
        description = _read_toml(description_path)
        robot_doc = description.get("robot", {})
        unknown = set(robot_doc) - _ROBOT_KEYS
        if unknown:
            raise RobotModelError(f"{description_path}: [robot]: unknown keys {sorted(unknown)}; known: {sorted(_ROBOT_KEYS)}")
        name = robot_doc.get("name", description_path.stem)
        if "urdf" in robot_doc:
            urdf_path = (description_path.parent / robot_doc["urdf"]).resolve()
            package_dirs = (str(urdf_path.parent),)
        elif "example_robot_data" in robot_doc:
            urdf_path, package_dirs = _example_robot_data_urdf(robot_doc["example_robot_data"])
        else:
            raise RobotModelError(f"{description_path}: [robot] needs 'urdf' or 'example_robot_data'")
    elif src.suffix == ".urdf" or src.is_file():
        urdf_path = src.resolve()
        package_dirs = (str(urdf_path.parent),)
        sidecar = urdf_path.with_suffix(".sea.toml")
        if sea_file is None and sidecar.is_file():
            sea_file = sidecar
    else:
        urdf_path, package_dirs = _example_robot_data_urdf(str(source))
    robot_doc = description.get("robot", {})

    urdf, urdf_sea = _parse_urdf(urdf_path)
    try:
        model, collision_model, visual_model = pin.buildModelsFromUrdf(str(urdf_path), list(package_dirs))
    except Exception as exc:
        raise RobotModelError(f"{urdf_path}: Pinocchio cannot build the model: {exc}") from exc

    # lock joints (gripper fingers, mimic joints) at their initial value
    locked = list(locked_joints if locked_joints is not None else robot_doc.get("locked_joints", []))
    for joint in locked:
        if not model.existJointName(joint):
            raise RobotModelError(f"{urdf_path}: joint to lock {joint!r} does not exist; joints: {list(model.names[1:])}")
    if locked:
        lock_ids = [model.getJointId(j) for j in locked]
        q_ref = pin.neutral(model)
        model, (visual_model, collision_model) = pin.buildReducedModel(
            model, [visual_model, collision_model], lock_ids, q_ref
        )

    joint_names = tuple(model.names[1:])
    # SEA parameters: URDF <sea>, description, sidecar file, overrides (later wins)
    layers: list[tuple[str, dict[str, float], dict[str, dict[str, float]]]] = []
    if description_path is not None:
        layers.append((str(description_path), *_sidecar_values(description, description_path)))
    if sea_file is not None:
        sea_path = Path(sea_file)
        layers.append((str(sea_path), *_sidecar_values(_read_toml(sea_path), sea_path)))
    if sea_overrides:
        overrides = {k: v for k, v in sea_overrides.items()}
        defaults = overrides.pop("defaults", {})
        layers.append(("sea_overrides", *_sidecar_values({"defaults": defaults, "joints": overrides},
                                                          Path("sea_overrides"))))
    for where, _, per_joint in layers:
        for joint in per_joint:
            if joint not in joint_names:
                raise SEAParameterError(
                    f"{where}: SEA parameters for joint {joint!r}, which is not an actuated joint of "
                    f"{urdf_path.name}; actuated joints: {list(joint_names)}"
                )
    values: dict[str, list[float]] = {k: [] for k in ("K", "B", "D_theta", "D_q", "tau_max")}
    for joint in joint_names:
        merged: dict[str, float] = dict(_OPTIONAL_DEFAULTS)
        merged.update(urdf_sea.get(joint, {}))
        for _, defaults, per_joint in layers:
            merged.update(defaults)
            merged.update(per_joint.get(joint, {}))
        for fld, (toml_key, (attr, _)) in zip(("K", "B", "D_theta"), list(SEA_KEYS.items())[:3]):
            if fld not in merged:
                raise SEAParameterError(
                    f"{urdf_path}: joint {joint!r} has no SEA {toml_key.split('_')[0]} ({toml_key}): give it in "
                    f"a <transmission><sea {attr}=.../></transmission> of the URDF or in a sidecar "
                    f"[joints.{joint}] / [defaults] table"
                )
        _check_joint_values(joint, merged, where=str(urdf_path))
        for key in values:
            values[key].append(merged[key])
    sea = SEAParameters(joint_names, **{k: np.array(v) for k, v in values.items()})

    kind = task or robot_doc.get("task", "position")
    frame = task_frame or robot_doc.get("task_frame") or model.frames[len(model.frames) - 1].name
    q_init = q0 if q0 is not None else robot_doc.get("q0_rad")
    if q_init is None:
        q_init = np.zeros(model.nv)
    return SEARobot(
        name=name, model=model, visual_model=visual_model, collision_model=collision_model, sea=sea,
        task=TaskSpec(frame=frame, kind=kind), q0=np.asarray(q_init, dtype=float),
        urdf_path=urdf_path, package_dirs=package_dirs,
    )
