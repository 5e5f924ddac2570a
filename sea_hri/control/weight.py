"""Intent measure (9) and weight factor (10): how much the robot is in charge.

With ``ρ = ‖f‖²`` (``f`` the task-space force ``f_e`` [N], or the SEA output torque ``τ_o``
[N·m] in the one-joint experiment (65)), the force region function is (9)
``h = ρ − R²`` and, with ``a = (κR)² − R² < 0``, the weight factor (10) is

``w = 1 − {min[0, (min(0, h))⁴ − a⁴]}⁴ / a¹⁶``.

Worked out (``r = h / a``):

* ``‖f‖ ≤ κR`` (``r ≥ 1``): ``w = 1`` (robot-in-charge);
* ``‖f‖ ≥ R``  (``r ≤ 0``): ``w = 0`` (human-in-charge);
* in the band: ``w = 1 − (1 − r⁴)⁴``, which is C² (C³ in fact) at both edges.

Limits: ``R = ∞`` gives ``w ≡ 1`` (fully robot-in-charge, (17)); ``R = 0`` gives ``w ≡ 0``
(fully human-in-charge, (18)). Both are accepted as exact limits.
"""

from __future__ import annotations

import math

import numpy as np

from ..core.errors import ConfigError


def force_region(f: np.ndarray, R: float) -> float:
    """Force region function (9) ``h(f) = ‖f‖² − R²`` [N²]."""
    return float(np.dot(f, f)) - R * R


class WeightFactor:
    """The weight factor (10) for a region radius ``R`` and band parameter ``κ``.

    Args:
        R: Radius of the force (torque) region [N] (or [N·m]), ``0 ≤ R ≤ ∞``.
        kappa: ``0 < κ < 1``: ``w = 1`` for ``‖f‖ ≤ κR``.

    Raises:
        ConfigError: ``R`` negative or NaN, ``κ`` outside ``(0, 1)``.
    """

    def __init__(self, R: float, kappa: float) -> None:
        if not (R >= 0):  # catches NaN
            raise ConfigError(f"R = {R!r}: the force region radius must be >= 0 (inf allowed)")
        if not (0.0 < kappa < 1.0):
            raise ConfigError(f"kappa = {kappa!r}: must satisfy 0 < kappa < 1")
        self.R = float(R)
        self.kappa = float(kappa)
        self._a = (kappa * R) ** 2 - R * R if math.isfinite(R) else -math.inf
        self._R2 = self.R * self.R
        self._quick = self.R > 0.0  # ρ − R² ≤ a  ⇒  w = 1 (R = ∞ included), tested first in __call__

    def of_norm_sq(self, rho: float) -> tuple[float, float, float]:
        """``(w, dw/dρ, d²w/dρ²)`` as functions of ``ρ = ‖f‖²`` [N²] (units 1, 1/N², 1/N⁴)."""
        if math.isinf(self.R):
            return 1.0, 0.0, 0.0
        if self.R == 0.0:
            return 0.0, 0.0, 0.0
        a = self._a
        h = rho - self.R * self.R
        if h <= a:
            return 1.0, 0.0, 0.0
        if h >= 0.0:
            return 0.0, 0.0, 0.0
        r = h / a  # in (0, 1)
        r3 = r * r * r
        u = 1.0 - r3 * r  # 1 − r⁴
        u2 = u * u
        w = 1.0 - u2 * u2
        dw_dr = 16.0 * r3 * u2 * u
        d2w_dr2 = 48.0 * r * r * u2 * u - 192.0 * r3 * r3 * u2
        return w, dw_dr / a, d2w_dr2 / (a * a)

    def __call__(self, f: np.ndarray) -> float:
        """``w(f)`` (10), dimensionless in ``[0, 1]``."""
        rho = float(f.dot(f)) if type(f) is np.ndarray else float(np.dot(f, f))
        if self._quick and rho - self._R2 <= self._a:  # the robot-in-charge branch of of_norm_sq
            return 1.0
        return self.of_norm_sq(rho)[0]

    def value_and_gradient(self, f: np.ndarray) -> tuple[float, np.ndarray]:
        """``(w(f), ∂w/∂f)``; the gradient is ``2 f dw/dρ`` [1/N]."""
        w, dw, _ = self.of_norm_sq(float(np.dot(f, f)))
        return w, 2.0 * dw * np.asarray(f, dtype=float)
