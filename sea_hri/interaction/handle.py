"""The human of ``sea-hri play``: a handle dragged in the browser, pulling the arm through a capped spring.

:class:`HandleInput` holds the latest handle point ``p_h`` [m] (world frame) with the wall-clock
time it arrived; any thread may :meth:`~HandleInput.set` or :meth:`~HandleInput.release` it.
:class:`HandleSpring` is a :class:`~sea_hri.interaction.human.HumanModel`: the force on the task
point ``p(q)`` is the capped spring

    f = k (p_h − p),  scaled down to ``|f| = f_max`` when longer,

in world coordinates [N]. For a position task (``xz``, ``xy``, ``yz``, ``position``) ``f_e`` is
the task rows of ``f``; for a joint task ``f_e = J_v(q)ᵀ f`` [N·m] (the spring pulls the last frame,
or the task frame when named, and the arm feels the joint torques of that pull). No handle, a
released one, or one not refreshed for ``stale_s`` (a browser gone) gives ``f_e = 0``.
The force enters the plant as the human's and is seen by the controller's force intent (9)-(10)
like any scripted push.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..core.validation import positive
from ..model.robot import TASK_KINDS, SEARobot


@dataclass(frozen=True)
class HandleSpringConfig:
    """The spring of the handle.

    Attributes:
        stiffness_N_per_m: ``k`` [N/m] (default 400: 4 cm of drag gives 16 N).
        max_force_N: ``f_max`` [N], the cap of ``|f|`` (default 20).
        stale_s: Input older than this [s] (wall clock) counts as released (default 0.5).
    """

    stiffness_N_per_m: float = 400.0
    max_force_N: float = 20.0
    stale_s: float = 0.5

    def __post_init__(self) -> None:
        positive("handle stiffness_N_per_m", self.stiffness_N_per_m, "N/m")
        positive("handle max_force_N", self.max_force_N, "N")
        positive("handle stale_s", self.stale_s, "s")


class HandleInput:
    """The latest handle point [m] (world) and when it came, shared between threads.

    Args:
        clock: Wall clock [s] (``time.monotonic``).
    """

    def __init__(self, clock: Callable[[], float] = time.monotonic) -> None:
        self._clock = clock
        self._lock = threading.Lock()
        self._point = np.zeros(3)
        self._stamp = -math.inf
        self._active = False

    def set(self, point: np.ndarray | list[float], stamp: float | None = None) -> None:
        """The handle is held at ``point`` (3,) [m] (non-finite points are ignored) at ``stamp`` [s] (now)."""
        p = np.asarray(point, dtype=float).reshape(-1)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            return
        with self._lock:
            self._point[:] = p
            self._stamp = self._clock() if stamp is None else float(stamp)
            self._active = True

    def release(self) -> None:
        """The handle is let go."""
        with self._lock:
            self._active = False

    def latest(self, out: np.ndarray, max_age_s: float) -> bool:
        """Copy the held point into ``out`` (3,) and return True, or False when released or older than ``max_age_s``."""
        with self._lock:
            if not self._active or self._clock() - self._stamp > max_age_s:
                return False
            out[:] = self._point
            return True


class HandleSpring:
    """The human force of a dragged handle (module doc): ``force(t, x, x')`` → ``f_e`` (m,).

    Args:
        robot: The robot (its task kind and frame).
        handle: The shared :class:`HandleInput`.
        config: The spring.
    """

    def __init__(self, robot: SEARobot, handle: HandleInput, config: HandleSpringConfig | None = None) -> None:
        self.robot = robot
        self.handle = handle
        self.config = config or HandleSpringConfig()
        self.rows = TASK_KINDS[robot.task.kind]
        model = robot.model
        if robot.task.frame and model.existFrame(robot.task.frame):
            self.frame_id = model.getFrameId(robot.task.frame)
        else:
            self.frame_id = len(model.frames) - 1
        self._data = model.createData()
        self._p_h = np.zeros(3)
        self._f = np.zeros(3)
        self.last_force_N = np.zeros(3)  #: the world spring force [N] of the last call

    def point(self, x: np.ndarray) -> np.ndarray:
        """The world point [m] (3,) the spring pulls, at task coordinates ``x`` (rows not in the task: 0)."""
        if self.rows is None:
            pin.framesForwardKinematics(self.robot.model, self._data, self.robot.configuration(x))
            return self._data.oMf[self.frame_id].translation.copy()
        p = np.zeros(3)
        p[list(self.rows)] = x
        return p

    def spring(self, p_h: np.ndarray, p: np.ndarray) -> np.ndarray:
        """``f = k (p_h − p)`` [N], scaled to ``|f| = f_max`` when longer (a new array)."""
        f = self.config.stiffness_N_per_m * (np.asarray(p_h, dtype=float) - p)
        norm = float(np.linalg.norm(f))
        if norm > self.config.max_force_N:
            f *= self.config.max_force_N / norm
        return f

    def force(self, t: float, x: np.ndarray, dx: np.ndarray) -> np.ndarray:
        """``f_e`` (m,) [N, or N·m for a joint task] at task position ``x``; zero without a fresh handle."""
        x = np.asarray(x, dtype=float)
        if not self.handle.latest(self._p_h, self.config.stale_s):
            self.last_force_N[:] = 0.0
            return np.zeros(x.shape)
        if self.rows is not None:
            p = self._p_h.copy()
            p[list(self.rows)] = x  # the rows outside the task do not pull
            f = self.spring(self._p_h, p)
            self.last_force_N[:] = f
            return f[list(self.rows)]
        model, data = self.robot.model, self._data
        qp = self.robot.configuration(x)
        J = pin.computeFrameJacobian(model, data, qp, self.frame_id, pin.LOCAL_WORLD_ALIGNED)
        p = data.oMf[self.frame_id].translation
        f = self.spring(self._p_h, p)
        self.last_force_N[:] = f
        return np.asarray(J).reshape(6, self.robot.n)[:3].T @ f
