"""Controller gains (paper's symbols, SI units) and the gain conditions (34), (39), (62).

Gains of the desired input (15)-(16), the motor level (51)-(54), the observer (49)-(50)
and the weight factor (10). Defaults are the paper's section V-A ("well tuned") values.

Conditions, evaluated at the worst weight ``w = 0`` (``w K_q ≥ 0`` only helps) with a
lower bound ``D_q`` of the (unknown) link friction:

* (34) ``α_θ² λmin[K_θ D_q] > ¼ λmax[K²]``: the 2n×2n ``P`` of (33) is positive definite,
  which gives the passivity (38) of the law without observer;
* (62) its three scalar conditions (the first is (34)): the 4n×4n ``P`` of (61) is positive
  definite, which gives (38) for the law with the observer (49)-(54) that this package runs;
* (39) ``2 λmin[P] − 1 > 0`` (Theorem 1), reported for both ``P`` (33) and (61).

Only (34) and (62) are *required* (:attr:`GainReport.ok`). (39) is reported but advisory:
it comes from Young's inequality with unit weight, ``sᵀτ ≤ ½‖s‖² + ½‖τ‖²``; with the
weight ``ε`` instead (``sᵀτ ≤ ε/2‖s‖² + 1/(2ε)‖τ‖²``) the proof of Theorem 1 only needs
``2λmin[P] − ε > 0`` for some ``ε > 0``, i.e. ``P > 0``. (39) is also not unit-consistent
(``λmin[P]`` is in N·m·s/rad). Note: with the paper's gains, ``K = 50`` and ``D_q = 2.5``,
(62) holds and (39) holds for (33) but not for (61) (``λmin = 0.465``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields

import numpy as np

from ..core.errors import ConfigError
from ..core.validation import positive

#: A gain that is the same on every joint (float) or one value per joint / parameter.
GainValue = float | tuple[float, ...]


def _as_gain(name: str, value: object, positive: bool = True) -> GainValue:
    if isinstance(value, bool):
        raise ConfigError(f"gain {name} = {value!r} is not a number")
    if isinstance(value, (int, float, np.floating, np.integer)):
        v = float(value)
        if not math.isfinite(v) or (v <= 0 if positive else v < 0):
            raise ConfigError(f"gain {name} = {value!r} must be finite and {'> 0' if positive else '>= 0'}")
        return v
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"gain {name} = {value!r} is not a number or a sequence of numbers") from exc
    if arr.size == 0 or not np.all(np.isfinite(arr)) or np.any(arr <= 0 if positive else arr < 0):
        raise ConfigError(f"gain {name} = {value!r}: every entry must be finite and {'> 0' if positive else '>= 0'}")
    return tuple(float(x) for x in arr)


@dataclass(frozen=True)
class Gains:
    """Gains of the adaptive HRI controller, named as in the paper (SI units).

    A gain marked *(n)* is a float (same on every joint: ``x·I``) or a tuple with one entry
    per joint; ``L_q`` may have one entry per parameter of ``ψ_q`` (per-parameter scaling).

    Attributes:
        alpha_q: ``α_q`` [1/s], position gain of the reference (12).
        K_q: ``K_q`` [N·m·s/rad] *(n)*, sliding-vector gain of (15).
        L_q: ``L_q`` [(parameter unit)²/(N·m·rad/s·s)] *(p)*, adaptation gain of (16).
        alpha_theta: ``α_θ`` [1/s], motor position gain (51)-(52).
        K_theta: ``K_θ`` [N·m·s/rad] *(n)*, motor sliding gain (53).
        L_theta: ``L_θ`` [(N·m·s/rad)²/(N·m·rad)] *(n)*, adaptation gain of ``D_θ`` (54).
        gamma_p: ``γ_p`` [1/s], bandwidth of the normalised prediction-error term of (16)
            (beyond the paper; 0: the printed term ``L_q W_qᵀ e_p``). With ``γ_p > 0`` the
            composite term is ``L_q W_qᵀ N e_p``, ``N = γ_p (W_q L_q W_qᵀ + ε I)⁻¹``, so the
            prediction error decays at ``γ_p`` whatever the robot, its parameters' units or
            the size of ``L_q`` (see :mod:`sea_hri.control.robot_level`).
        beta: ``β`` [1/s], observer gain (49).
        K_e: ``K_e`` [N·m/rad] *(n)*, observer gain (49).
        L_o: ``L_o`` *(n)*, observer adaptation gain of ``D_θ`` (50).
        R: Radius of the force region (9) [N] (or [N·m] with a torque intent); ``inf``:
            always robot-in-charge, ``0``: always human-in-charge.
        kappa: ``κ`` in (0, 1) of the weight factor (10).
    """

    alpha_q: float = 4.0
    K_q: GainValue = 20.0
    L_q: GainValue = 5e-5
    gamma_p: float = 5.0
    alpha_theta: float = 4.0
    K_theta: GainValue = 20.0
    L_theta: GainValue = 5e-4
    beta: float = 100.0
    K_e: GainValue = 80.0
    L_o: GainValue = 20.0
    R: float = 2.0
    kappa: float = 0.7

    def __post_init__(self) -> None:
        object.__setattr__(self, "gamma_p", positive("gain gamma_p", self.gamma_p, allow_zero=True))
        for name in ("alpha_q", "alpha_theta", "beta"):
            value = _as_gain(name, getattr(self, name))
            if isinstance(value, tuple):
                raise ConfigError(f"gain {name} must be a scalar, got {getattr(self, name)!r}")
            object.__setattr__(self, name, value)
        for name in ("K_q", "K_theta", "K_e"):
            object.__setattr__(self, name, _as_gain(name, getattr(self, name)))
        for name in ("L_q", "L_theta", "L_o"):  # 0 switches adaptation off
            object.__setattr__(self, name, _as_gain(name, getattr(self, name), positive=False))
        object.__setattr__(self, "R", positive("gain R", self.R, allow_zero=True, allow_inf=True))
        if not (0.0 < float(self.kappa) < 1.0):
            raise ConfigError(f"gain kappa = {self.kappa!r} must satisfy 0 < kappa < 1")
        object.__setattr__(self, "kappa", float(self.kappa))

    def vector(self, name: str, size: int) -> np.ndarray:
        """Gain ``name`` as an array of length ``size`` (broadcast from a scalar).

        Raises:
            ConfigError: a tuple gain whose length is not ``size``.
        """
        value = getattr(self, name)
        if isinstance(value, float):
            return np.full(size, value)
        if len(value) != size:
            raise ConfigError(f"gain {name} has {len(value)} entries, expected 1 or {size}")
        return np.array(value)

    def replace(self, **changes: object) -> Gains:
        """A copy with some gains changed (validated)."""
        known = {f.name for f in fields(self)}
        unknown = set(changes) - known
        if unknown:
            raise ConfigError(f"unknown gain(s) {sorted(unknown)}; known: {sorted(known)}")
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        values.update(changes)
        return Gains(**values)


#: The four gain settings of the paper's gain study (Fig. 7); ``L_*`` as in V-A.
FIG7_SETTINGS: dict[str, Gains] = {
    "very_small": Gains(alpha_q=1.0, alpha_theta=1.0, K_q=15.0, K_theta=1.0, beta=1.0, K_e=8.0),
    "small": Gains(alpha_q=1.0, alpha_theta=4.0, K_q=15.0, K_theta=20.0, beta=100.0, K_e=80.0),
    "well_tuned": Gains(),
    "too_large": Gains(alpha_q=10.0, alpha_theta=4.0, K_q=20.0, K_theta=20.0, beta=100.0, K_e=80.0),
}


@dataclass(frozen=True)
class Condition:
    """One scalar condition ``lhs > rhs``.

    Attributes:
        name: E.g. ``"(34)"``, ``"(62b)"``.
        lhs, rhs: Both sides (SI).
        required: Whether :attr:`GainReport.ok` depends on it.
        lhs_terms, rhs_terms: The gains and parameters of each side, in words (e.g.
            ``"alpha_theta² min(K_theta D_q)"``); empty: not named.
    """

    name: str
    lhs: float
    rhs: float
    required: bool = True
    lhs_terms: str = ""
    rhs_terms: str = ""

    @property
    def holds(self) -> bool:
        """``lhs > rhs``."""
        return bool(self.lhs > self.rhs)

    @property
    def margin(self) -> float:
        """``lhs − rhs`` (> 0 when the condition holds)."""
        return self.lhs - self.rhs

    @property
    def ratio(self) -> float:
        """``lhs / rhs`` (> 1 when the condition holds and ``rhs > 0``)."""
        return self.lhs / self.rhs if self.rhs != 0 else math.inf

    def __str__(self) -> str:
        state = "holds" if self.holds else "FAILS"
        tag = "" if self.required else " (advisory)"
        if self.lhs_terms or self.rhs_terms:
            return (
                f"{self.name}{tag}: {self.lhs_terms} = {self.lhs:.6g} > {self.rhs_terms} = {self.rhs:.6g} "
                f"{state} (margin {self.margin:.4g}, ratio {self.ratio:.3g})"
            )
        return f"{self.name}{tag}: {self.lhs:.6g} > {self.rhs:.6g} {state} (margin {self.margin:.4g})"


@dataclass(frozen=True)
class GainReport:
    """Result of :func:`check_gains`.

    Attributes:
        conditions: (34), (39) for P(33), (39) for P(61), (62a), (62b), (62c).
        lambda_min_P33, lambda_min_P61: Smallest eigenvalues of (33) and (61) at ``w = 0``.
        D_q_lower_bound: The friction bound used [N·m·s/rad], shape ``(n,)``.
    """

    conditions: tuple[Condition, ...]
    lambda_min_P33: float
    lambda_min_P61: float
    D_q_lower_bound: np.ndarray

    @property
    def ok(self) -> bool:
        """Whether every required condition ((34), (62)) holds."""
        return all(c.holds for c in self.conditions if c.required)

    @property
    def failed(self) -> tuple[Condition, ...]:
        """The required conditions that fail."""
        return tuple(c for c in self.conditions if c.required and not c.holds)

    def __getitem__(self, name: str) -> Condition:
        for c in self.conditions:
            if c.name == name:
                return c
        raise KeyError(name)

    def __str__(self) -> str:
        lines = [str(c) for c in self.conditions]
        lines.append(f"lambda_min P(33) = {self.lambda_min_P33:.6g}, P(61) = {self.lambda_min_P61:.6g} (w = 0)")
        return "\n".join(lines)


def _vec(name: str, value: float | Sequence[float] | np.ndarray, n: int) -> np.ndarray:
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.size == 1:
        arr = np.full(n, float(arr[0]))
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name} = {value!r}: expected a finite scalar or {n} values")
    return arr


def p_matrices(gains: Gains, K: np.ndarray, D_q: np.ndarray, w: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """The matrices ``P`` of (33) (2n×2n) and (61) (4n×4n) at weight ``w``.

    Args:
        gains: Controller gains. K: SEA stiffness [N·m/rad] (n,). D_q: link friction (n,).
        w: Weight factor in [0, 1].
    """
    n = K.size
    Kq = gains.vector("K_q", n)
    Kt = gains.vector("K_theta", n)
    Ke = gains.vector("K_e", n)
    at, beta = gains.alpha_theta, gains.beta
    Z = np.zeros((n, n))
    A = np.diag(D_q + w * Kq)
    Kh = np.diag(0.5 * K)
    P33 = np.block([[A, -Kh], [-Kh, np.diag(at * at * Kt)]])
    P61 = np.block(
        [
            [A, -Kh, Z, Kh],
            [-Kh, np.diag(at * at * Kt), Z, Z],
            [Z, Z, np.diag(Kt), np.diag(0.5 * Ke)],
            [Kh, Z, np.diag(0.5 * Ke), np.diag(beta * Ke)],
        ]
    )
    return P33, P61


def check_gains(
    gains: Gains, K: float | Sequence[float] | np.ndarray, D_q_lower_bound: float | Sequence[float] | np.ndarray
) -> GainReport:
    """Evaluate (34), (39) and (62) at ``w = 0`` for the stiffness ``K`` and a friction bound.

    All matrices are diagonal, so ``λmin[K_θ D_q]`` is the smallest product, etc.

    Args:
        gains: Controller gains.
        K: SEA stiffness [N·m/rad], scalar or (n,).
        D_q_lower_bound: Lower bound of the link-side viscous friction [N·m·s/rad], scalar or (n,).

    Returns:
        A :class:`GainReport`; ``report.ok`` is True when (34) and (62) hold.

    Raises:
        ConfigError: non-finite inputs, mismatched sizes, ``K ≤ 0`` or ``D_q < 0``.
    """
    K_arr = np.asarray(K, dtype=float).reshape(-1)
    D_arr = np.asarray(D_q_lower_bound, dtype=float).reshape(-1)
    n = max(K_arr.size, D_arr.size)
    for name in ("K_q", "K_theta", "K_e"):
        value = getattr(gains, name)
        if isinstance(value, tuple):
            n = max(n, len(value))
    K_arr = _vec("K", K_arr, n)
    D_arr = _vec("D_q_lower_bound", D_arr, n)
    if np.any(K_arr <= 0):
        raise ConfigError(f"K = {K!r} must be > 0")
    if np.any(D_arr < 0):
        raise ConfigError(f"D_q_lower_bound = {D_q_lower_bound!r} must be >= 0")
    Kt = gains.vector("K_theta", n)
    Ke = gains.vector("K_e", n)
    at2 = gains.alpha_theta**2
    beta = gains.beta
    a1 = at2 * float(np.min(Kt * D_arr))
    b1 = 0.25 * float(np.max(K_arr**2))
    a2 = beta * float(np.min(Kt))
    b2 = 0.25 * float(np.max(Ke))
    lhs3 = float(np.min(Ke)) * (a2 - b2) * (a1 - b1)
    rhs3 = 0.25 * at2 * float(np.max(Kt**2 * K_arr**2))
    P33, P61 = p_matrices(gains, K_arr, D_arr, w=0.0)
    l33 = float(np.linalg.eigvalsh(P33)[0])
    l61 = float(np.linalg.eigvalsh(P61)[0])
    s34 = ("alpha_theta² min(K_theta D_q)", "max(K²)/4")
    conditions = (
        Condition("(34)", a1, b1, True, *s34),
        Condition("(39) P(33)", 2.0 * l33 - 1.0, 0.0, False, "2 lambda_min P(33) - 1", "0"),
        Condition("(39) P(61)", 2.0 * l61 - 1.0, 0.0, False, "2 lambda_min P(61) - 1", "0"),
        Condition("(62a)", a1, b1, True, *s34),
        Condition("(62b)", a2, b2, True, "beta min(K_theta)", "max(K_e)/4"),
        # the product is only meaningful when both factors are positive
        Condition(
            "(62c)",
            lhs3 if (a1 > b1 and a2 > b2) else -math.inf,
            rhs3,
            True,
            "min(K_e) [(62b) lhs - rhs] [(34) lhs - rhs]",
            "alpha_theta² max(K_theta² K²)/4",
        ),
    )
    return GainReport(conditions=conditions, lambda_min_P33=l33, lambda_min_P61=l61, D_q_lower_bound=D_arr)
