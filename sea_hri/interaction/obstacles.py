"""Obstacles in the robot's workspace and the clearance between them and every link of the arm.

An :class:`Obstacle` is a primitive shape (sphere, box, cylinder, capsule) fixed in the world
frame, present during ``[appears_at_s, disappears_at_s)``. :class:`ClearanceMonitor` adds the
obstacles to a copy of the robot's collision model (Pinocchio ``GeometryModel``, coal shapes and
meshes) with one collision pair (link geometry, obstacle) per link geometry and obstacle, and
evaluates the signed distances with ``pinocchio.computeDistances`` (coal's GJK/EPA): the clearance
of the whole arm, not of the end effector alone.

Sign convention: clearance ``d > 0`` [m] is the smallest distance between the two surfaces;
``d ≤ 0`` means contact or penetration (coal gives the negative penetration depth for primitive
pairs; for a mesh–primitive pair it may report 0 or a negative estimate).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import coal
import numpy as np
import pinocchio as pin

from ..core.errors import ConfigError
from ..model.robot import TASK_KINDS, SEARobot

#: Shapes and the size keys each needs.
SHAPES: dict[str, tuple[str, ...]] = {
    "sphere": ("radius_m",),
    "box": ("size_m",),
    "cylinder": ("radius_m", "length_m"),
    "capsule": ("radius_m", "length_m"),
}


def _vector(value: Sequence[float] | np.ndarray, size: int, key: str) -> np.ndarray:
    try:
        array = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{key} must be a list of {size} numbers, got {value!r}") from exc
    if array.shape != (size,) or not np.all(np.isfinite(array)):
        raise ConfigError(f"{key} must be a list of {size} finite numbers, got {value!r}")
    array.setflags(write=False)
    return array


@dataclass(frozen=True)
class Obstacle:
    """A primitive obstacle fixed in the world frame.

    Attributes:
        name: Unique name (also the meshcat node name).
        shape: ``sphere`` | ``box`` | ``cylinder`` | ``capsule`` (cylinder and capsule axes along
            the world z axis before ``rpy_rad``).
        position_m: Centre in the world frame [m], shape ``(3,)``.
        radius_m: Radius [m] (sphere, cylinder, capsule).
        size_m: Full side lengths [m] (box), shape ``(3,)``.
        length_m: Length of the cylinder / of the capsule's straight part [m].
        rpy_rad: Orientation as roll, pitch, yaw [rad] (fixed axes x, y, z).
        appears_at_s: Time the obstacle appears [s].
        disappears_at_s: Time it is removed [s] (``inf``: stays).
        key: Dotted key of the obstacle in a scenario file, used in error messages.
    """

    name: str
    shape: str
    position_m: np.ndarray
    radius_m: float = 0.0
    size_m: np.ndarray | None = None
    length_m: float = 0.0
    rpy_rad: np.ndarray = field(default_factory=lambda: np.zeros(3))
    appears_at_s: float = 0.0
    disappears_at_s: float = math.inf
    key: str = field(default="obstacle", compare=False, repr=False)

    def __post_init__(self) -> None:
        k = self.key
        if not isinstance(self.name, str) or not self.name:
            raise ConfigError(f"{k}.name must be a non-empty string, got {self.name!r}")
        if self.shape not in SHAPES:
            raise ConfigError(f"{k}.shape: unknown shape {self.shape!r}; known: {sorted(SHAPES)}")
        object.__setattr__(self, "position_m", _vector(self.position_m, 3, f"{k}.position_m"))
        object.__setattr__(self, "rpy_rad", _vector(self.rpy_rad, 3, f"{k}.rpy_rad"))
        needs = SHAPES[self.shape]
        if "radius_m" in needs and not (self.radius_m > 0 and math.isfinite(self.radius_m)):
            raise ConfigError(f"{k}.radius_m must be > 0 for a {self.shape}, got {self.radius_m!r}")
        if "length_m" in needs and not (self.length_m > 0 and math.isfinite(self.length_m)):
            raise ConfigError(f"{k}.length_m must be > 0 for a {self.shape}, got {self.length_m!r}")
        if "size_m" in needs:
            if self.size_m is None:
                raise ConfigError(f"{k}.size_m is required for a box")
            size = _vector(self.size_m, 3, f"{k}.size_m")
            if np.any(size <= 0):
                raise ConfigError(f"{k}.size_m must be > 0, got {list(size)}")
            object.__setattr__(self, "size_m", size)
        if not math.isfinite(self.appears_at_s) or self.appears_at_s < 0:
            raise ConfigError(f"{k}.appears_at_s must be a finite time >= 0, got {self.appears_at_s!r}")
        if not self.disappears_at_s > self.appears_at_s:
            raise ConfigError(
                f"{k}.disappears_at_s ({self.disappears_at_s}) must be later than appears_at_s ({self.appears_at_s})"
            )

    def present(self, t: float) -> bool:
        """Whether the obstacle is in the scene at time ``t`` [s]."""
        return self.appears_at_s <= t < self.disappears_at_s

    @property
    def placement(self) -> pin.SE3:
        """World placement of the obstacle (rotation from ``rpy_rad``, translation ``position_m``)."""
        return pin.SE3(pin.rpy.rpyToMatrix(*self.rpy_rad), np.array(self.position_m))

    @property
    def bounding_radius_m(self) -> float:
        """Radius [m] of the smallest sphere about ``position_m`` that contains the obstacle."""
        if self.shape == "sphere":
            return self.radius_m
        if self.shape == "box":
            assert self.size_m is not None  # required for a box (checked on construction)
            return 0.5 * float(np.linalg.norm(self.size_m))
        if self.shape == "cylinder":
            return math.hypot(self.radius_m, 0.5 * self.length_m)
        return self.radius_m + 0.5 * self.length_m  # capsule

    def geometry(self) -> coal.CollisionGeometry:
        """The coal collision shape (in the obstacle's own frame)."""
        if self.shape == "sphere":
            return coal.Sphere(self.radius_m)
        if self.shape == "box":
            assert self.size_m is not None  # required for a box (checked on construction)
            return coal.Box(*[float(s) for s in self.size_m])
        if self.shape == "cylinder":
            return coal.Cylinder(self.radius_m, self.length_m)
        return coal.Capsule(self.radius_m, self.length_m)

    def geometry_object(self) -> pin.GeometryObject:
        """A Pinocchio ``GeometryObject`` fixed to the world (joint 0, frame 0)."""
        obj = pin.GeometryObject(f"obstacle:{self.name}", 0, 0, self.placement, self.geometry())
        obj.meshColor = np.array([0.9, 0.2, 0.2, 0.6])
        return obj


@dataclass(frozen=True)
class Clearance:
    """Smallest clearance between the arm and the obstacles over a run.

    Attributes:
        min_m: Smallest signed distance [m] (``inf`` if no obstacle was ever present).
        t_s: Time of the minimum [s] (``nan`` if none).
        link: Name of the robot collision geometry at the minimum.
        obstacle: Name of the obstacle at the minimum.
        per_obstacle_m: Smallest distance per obstacle name [m].
        series_m: Smallest distance over all pairs at each evaluated sample [m] (``inf`` where no
            obstacle is present), shape ``(N,)``.
    """

    min_m: float
    t_s: float
    link: str
    obstacle: str
    per_obstacle_m: dict[str, float]
    series_m: np.ndarray


class ClearanceMonitor:
    """Signed distances between every collision geometry of a robot and a set of obstacles.

    Exact distances use the robot's collision geometry as it is (meshes as coal BVH models).
    For runs, :meth:`over_log` finds the exact smallest distance without evaluating every mesh
    at every sample: the convex hull of a mesh contains it, so the hull distance (coal GJK, a few
    µs) is a lower bound of the mesh distance; samples and pairs whose lower bound is not below
    the best exact distance found so far cannot hold the minimum and are skipped.

    Args:
        robot: The robot; its ``collision_model`` must have at least one geometry.
        obstacles: The obstacles (unique names).

    Raises:
        ConfigError: duplicate obstacle names or a robot without collision geometry.
    """

    def __init__(self, robot: SEARobot, obstacles: Sequence[Obstacle]) -> None:
        names = [o.name for o in obstacles]
        if len(set(names)) != len(names):
            raise ConfigError(f"obstacles: names must be unique, got {names}")
        if robot.collision_model.ngeoms == 0:
            raise ConfigError(f"robot {robot.name!r} has no collision geometry: clearance cannot be computed")
        self.robot = robot
        self.obstacles = tuple(obstacles)
        self.link_names = tuple(obj.name for obj in robot.collision_model.geometryObjects)
        self.geometry_model = pin.GeometryModel()
        self._hull_model = pin.GeometryModel()
        for obj in robot.collision_model.geometryObjects:
            self.geometry_model.addGeometryObject(obj)
            self._hull_model.addGeometryObject(
                pin.GeometryObject(obj.name, obj.parentJoint, obj.parentFrame, obj.placement, _hull(obj.geometry))
            )
        n_links = robot.collision_model.ngeoms
        pair_link: list[int] = []
        pair_obstacle: list[int] = []
        for j, obstacle in enumerate(self.obstacles):
            gid = self.geometry_model.addGeometryObject(obstacle.geometry_object())
            self._hull_model.addGeometryObject(obstacle.geometry_object())
            for i in range(n_links):
                self.geometry_model.addCollisionPair(pin.CollisionPair(i, gid))
                self._hull_model.addCollisionPair(pin.CollisionPair(i, gid))
                pair_link.append(i)
                pair_obstacle.append(j)
        self._pair_link = np.array(pair_link, dtype=int)
        self._pair_obstacle = np.array(pair_obstacle, dtype=int)
        self.geometry_data = pin.GeometryData(self.geometry_model)
        self._hull_data = pin.GeometryData(self._hull_model)
        self._data = robot.model.createData()
        self._distances = np.empty(len(pair_link))

    @property
    def n_pairs(self) -> int:
        """Number of (link geometry, obstacle) pairs."""
        return len(self._pair_link)

    def distances(self, q: np.ndarray) -> np.ndarray:
        """Exact signed distances [m] of every pair at joint coordinates ``q`` [rad], shape ``(n_pairs,)``.

        The returned array is reused by the next call; copy it to keep it.
        """
        return self._all(self.geometry_model, self.geometry_data, q)

    def lower_bounds(self, q: np.ndarray) -> np.ndarray:
        """Lower bounds [m] of :meth:`distances` (convex hulls of the meshes), ``(n_pairs,)`` (reused)."""
        return self._all(self._hull_model, self._hull_data, q)

    def _all(self, model: pin.GeometryModel, data: pin.GeometryData, q: np.ndarray) -> np.ndarray:
        pin.computeDistances(
            self.robot.model, self._data, model, data, self.robot.configuration(np.asarray(q, dtype=float))
        )
        results = data.distanceResults
        for k in range(len(self._distances)):
            self._distances[k] = results[k].min_distance
        return self._distances

    def min_distance(self, q: np.ndarray, t: float | None = None) -> tuple[float, str, str]:
        """``(distance [m], link geometry, obstacle)`` of the closest pair at ``q``.

        With ``t`` given, only obstacles present at ``t`` count (``inf`` if none is).
        """
        d = self.distances(q)
        mask = self._present_mask(t)
        if not mask.any():
            return math.inf, "", ""
        masked = np.where(mask, d, np.inf)
        k = int(np.argmin(masked))
        return float(masked[k]), self.link_names[self._pair_link[k]], self.obstacles[self._pair_obstacle[k]].name

    def _present_mask(self, t: float | None) -> np.ndarray:
        if t is None:
            return np.ones(self.n_pairs, dtype=bool)
        present = np.array([o.present(t) for o in self.obstacles], dtype=bool)
        return present[self._pair_obstacle] if self.n_pairs else np.zeros(0, dtype=bool)

    def over_log(self, t: np.ndarray, q: np.ndarray, stride: int = 1) -> Clearance:
        """Smallest clearance over a logged run (exact, whatever ``stride``).

        Args:
            t: Sample times [s], shape ``(N,)``.
            q: Joint coordinates [rad], shape ``(N, n)``.
            stride: The exact per-sample series ``series_m`` is evaluated every ``stride``-th
                sample (and at the last one); the minimum and the per-obstacle minima are exact
                over *all* samples (lower-bound pruning, class doc).

        Returns:
            The :class:`Clearance`; ``series_m`` is ``inf`` at samples not evaluated or without
            obstacle.
        """
        if stride < 1:
            raise ConfigError(f"clearance stride must be >= 1, got {stride}")
        t = np.asarray(t, dtype=float)
        q = np.asarray(q, dtype=float)
        N, P = len(t), self.n_pairs
        series = np.full(N, np.inf)
        per_obstacle = {o.name: math.inf for o in self.obstacles}
        if N == 0 or P == 0:
            return Clearance(math.inf, math.nan, "", "", per_obstacle, series)
        present = np.array([[o.present(float(ti)) for o in self.obstacles] for ti in t], dtype=bool)  # (N, n_obs)
        pair_present = present[:, self._pair_obstacle]  # (N, P)
        exact = np.full((N, P), np.nan)  # exact distances computed so far
        # exact series at the stride
        rows = list(range(0, N, stride))
        if rows[-1] != N - 1:
            rows.append(N - 1)
        for i in rows:
            if pair_present[i].any():
                exact[i] = self.distances(q[i])
                series[i] = np.min(np.where(pair_present[i], exact[i], np.inf))
        # lower bounds everywhere, then exact minimum per obstacle by pruning
        lower = np.full((N, P), np.inf)
        for k in np.flatnonzero(pair_present.any(axis=1)):
            lower[k] = np.where(pair_present[k], self.lower_bounds(q[k]), np.inf)
        best_pair: dict[int, tuple[float, int, int]] = {}
        for j, obstacle in enumerate(self.obstacles):
            cols = np.flatnonzero(self._pair_obstacle == j)
            known = np.where(np.isnan(exact[:, cols]) | ~pair_present[:, cols], np.inf, exact[:, cols])
            flat = int(np.argmin(known))
            best = (float(known.flat[flat]), flat // len(cols), int(cols[flat % len(cols)]))
            lb = lower[:, cols]
            order = np.argsort(lb.min(axis=1), kind="stable")
            for i in order:
                if not lb[i].min() < best[0]:
                    break
                todo = [c for c, col in enumerate(cols) if lb[i, c] < best[0] and np.isnan(exact[i, col])]
                if not todo:
                    continue
                pin.updateGeometryPlacements(
                    self.robot.model,
                    self._data,
                    self.geometry_model,
                    self.geometry_data,
                    self.robot.configuration(q[i]),
                )
                for c in todo:
                    col = int(cols[c])
                    exact[i, col] = pin.computeDistance(self.geometry_model, self.geometry_data, col).min_distance
                    if exact[i, col] < best[0]:
                        best = (float(exact[i, col]), int(i), col)
            per_obstacle[obstacle.name] = best[0]
            best_pair[j] = best
        j_min = min(best_pair, key=lambda j: best_pair[j][0])
        d_min, i_min, col_min = best_pair[j_min]
        if not math.isfinite(d_min):
            return Clearance(math.inf, math.nan, "", "", per_obstacle, series)
        return Clearance(
            min_m=d_min,
            t_s=float(t[i_min]),
            link=self.link_names[self._pair_link[col_min]],
            obstacle=self.obstacles[self._pair_obstacle[col_min]].name,
            per_obstacle_m=per_obstacle,
            series_m=series,
        )


def _hull(geometry: coal.CollisionGeometry) -> coal.CollisionGeometry:
    """The convex hull of a mesh (coal ``Convex``, contains the mesh), or a primitive as it is."""
    if isinstance(geometry, coal.BVHModelBase):
        geometry.buildConvexHull(True, "Qt")
        return geometry.convex
    return geometry


def task_point(robot: SEARobot, position_m: np.ndarray) -> np.ndarray:
    """The task coordinates of a world point [m] (the rows the robot's task keeps).

    Raises:
        ConfigError: for a ``joint`` task, which has no Cartesian coordinates.
    """
    rows = TASK_KINDS[robot.task.kind]
    if rows is None:
        raise ConfigError(f"robot {robot.name!r} has a joint-space task: obstacles need a Cartesian task")
    return np.asarray(position_m, dtype=float)[list(rows)].copy()
