"""Task map ``x = Γ(q)`` (1), Jacobian ``J`` (2), its time derivative ``J'``, damped pseudoinverse.

For a frame task the coordinates are rows of the frame origin's world position, the
Jacobian the matching rows of Pinocchio's ``LOCAL_WORLD_ALIGNED`` frame Jacobian
(so ``x' = J q'`` exactly), and ``J' = dJ/dt`` the matching rows of
``getFrameJacobianTimeVariation``. For the ``joint`` task, ``x = q``, ``J = I``, ``J' = 0``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..core.errors import RobotModelError
from .robot import TASK_KINDS, SEARobot, resolve_frame

_LWA = pin.LOCAL_WORLD_ALIGNED


class TaskKinematics:
    """Evaluates ``x``, ``J`` and ``J'`` of a robot's task, into preallocated arrays.

    It owns a Pinocchio ``Data`` of its own, so it never disturbs other users of the model.

    Attributes after :meth:`update`:
        x: Task coordinates [m] (or [rad] for ``joint``), shape ``(m,)``.
        J: Task Jacobian, shape ``(m, n)``.
        dJ: Its time derivative ``J'(q, q')``, shape ``(m, n)``.
    """

    def __init__(self, robot: SEARobot) -> None:
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        self.rows = TASK_KINDS[robot.task.kind]
        n, m = robot.n, robot.m
        self.x = np.zeros(m)
        self.J = np.zeros((m, n))
        self.dJ = np.zeros((m, n))
        if self.rows is None:
            self.J[:] = np.eye(n)
            self.frame_id = -1
        else:
            self.frame_id = resolve_frame(robot.model, robot.task.frame)
        self._rows = None if self.rows is None else _as_slice(self.rows)
        self._continuous = robot.has_continuous_joints

    def update(self, q: np.ndarray, dq: np.ndarray) -> None:
        """Compute ``x(q)``, ``J(q)``, ``J'(q, q')`` for joint coordinates ``q`` [rad], ``q'`` [rad/s]."""
        rows = self._rows
        if rows is None:
            self.x[...] = q
            return
        model, data, frame = self.model, self.data, self.frame_id
        qp = self.robot.configuration(q) if self._continuous else q
        pin.computeJointJacobiansTimeVariation(model, data, qp, dq)
        self.x[...] = pin.updateFramePlacement(model, data, frame).translation[rows]
        self.J[...] = pin.getFrameJacobian(model, data, frame, _LWA)[rows]
        self.dJ[...] = pin.getFrameJacobianTimeVariation(model, data, frame, _LWA)[rows]

    def position(self, q: np.ndarray) -> np.ndarray:
        """Task coordinates ``x = Γ(q)`` (1) (a copy)."""
        if self._rows is None:
            return np.array(q, dtype=float)
        pin.framesForwardKinematics(self.model, self.data, self.robot.configuration(q))
        return self.data.oMf[self.frame_id].translation[self._rows].copy()

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Task Jacobian ``J(q)`` (2) (a copy)."""
        self.update(q, np.zeros(self.robot.n))
        return self.J.copy()


def task_rank(robot: SEARobot, q: np.ndarray, tol: float = 1e-9) -> int:
    """Rank of the task Jacobian ``J(q)`` (2) at ``q`` [rad]: singular values above ``tol·max(1, σ_max)``
    (any ``n``; a ``joint`` task has rank ``n``)."""
    rows = TASK_KINDS[robot.task.kind]
    if rows is None:
        return robot.n
    model = robot.model
    data = model.createData()
    frame = resolve_frame(model, robot.task.frame)
    pin.computeJointJacobians(model, data, robot.configuration(np.asarray(q, dtype=float)))
    J = np.asarray(pin.getFrameJacobian(model, data, frame, _LWA)).reshape(6, model.nv)[list(rows)]
    sv = np.linalg.svd(J, compute_uv=False)
    return int(np.sum(sv > tol * max(1.0, float(sv.max(initial=0.0)))))


def check_task_rank(robot: SEARobot, q: np.ndarray, where: str) -> None:
    """Raise if the task Jacobian at ``q`` [rad] has rank below ``m`` (the task frame cannot move
    along every task coordinate there); a ``joint`` task always passes.

    Raises:
        RobotModelError: naming ``where``, the frame, the task, the rank and ``q``.
    """
    if robot.task.kind == "joint":
        return
    r = task_rank(robot, q)
    if r < robot.m:
        q_text = np.array2string(np.asarray(q, dtype=float), precision=4, separator=", ")
        raise RobotModelError(
            f"{where}: the task Jacobian of frame {robot.task.frame!r} ({robot.task.kind}, {robot.m} coordinates) "
            f"has rank {r} at q = {q_text} rad: the frame cannot move along every task coordinate there; "
            "choose another task frame (task_frame), a point off its joint axes (task_offset_m), a task of fewer "
            "coordinates, or another q0",
            path=str(robot.urdf_path),
        )


def _as_slice(rows: tuple[int, ...]) -> slice | list[int]:
    """The rows as a basic slice when evenly spaced (a view, cheaper than fancy indexing)."""
    steps = {b - a for a, b in zip(rows, rows[1:])}
    if len(rows) == 1:
        return slice(rows[0], rows[0] + 1)
    if len(steps) == 1 and min(steps) > 0:
        return slice(rows[0], rows[-1] + 1, steps.pop())
    return list(rows)


def damped_pinv(J: np.ndarray, damping: float) -> np.ndarray:
    """Singularity-robust pseudoinverse ``J⁺ = Jᵀ (J Jᵀ + λ² I)⁻¹`` (damped least squares).

    Args:
        J: Jacobian, shape ``(m, n)`` with ``m ≤ n``.
        damping: ``λ`` [same unit as the singular values of J], ≥ 0; ``0`` gives the
            Moore–Penrose inverse of a full-row-rank ``J``.

    Returns:
        ``J⁺``, shape ``(n, m)``. Uses one linear solve, no SVD (cheaper than ``np.linalg.pinv``).
    """
    A = J @ J.T
    A.flat[:: A.shape[0] + 1] += damping * damping
    return np.linalg.solve(A, J).T


def damped_pinv_dot_times(
    J: np.ndarray, dJ: np.ndarray, J_pinv: np.ndarray, damping: float, u: np.ndarray
) -> np.ndarray:
    """``(J⁺)' u`` for the damped pseudoinverse, without forming ``(J⁺)'``.

    With ``A = J Jᵀ + λ² I`` and ``J⁺ = Jᵀ A⁻¹``:
    ``(J⁺)' = J'ᵀ A⁻¹ − J⁺ (J' Jᵀ + J J'ᵀ) A⁻¹``, so with ``y = A⁻¹ u``:
    ``(J⁺)' u = J'ᵀ y − J⁺ (J' (Jᵀ y) + J (J'ᵀ y))``.

    Args:
        J, dJ: Jacobian and its time derivative, shape ``(m, n)``.
        J_pinv: ``damped_pinv(J, damping)``, shape ``(n, m)``.
        damping: ``λ``, as given to :func:`damped_pinv`.
        u: Task-space vector, shape ``(m,)``.
    """
    A = J @ J.T
    A.flat[:: A.shape[0] + 1] += damping * damping
    y = np.linalg.solve(A, u)
    return dJ.T @ y - J_pinv @ (dJ @ (J.T @ y) + J @ (dJ.T @ y))
