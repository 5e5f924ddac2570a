"""Measurement noise of the simulated plant: white Gaussian, seeded, in SI units."""

from __future__ import annotations

from dataclasses import dataclass

from ..core.validation import integer, positive


@dataclass(frozen=True)
class NoiseConfig:
    """Gaussian measurement noise (standard deviations, SI), white, seeded.

    The noise is added to the returned :class:`~sea_hri.core.measurement.Measurement` only; the
    true state is never disturbed. ``tau_o = K (θ_meas − q_meas)`` inherits the noise of
    ``q`` and ``θ``. The generator is re-seeded with ``seed`` at every ``reset``, so a run
    is reproducible.

    Attributes:
        q_rad: Link angle noise [rad].
        dq_rad_s: Link velocity noise [rad/s].
        theta_rad: Motor angle noise [rad].
        dtheta_rad_s: Motor velocity noise [rad/s].
        force_N: Force sensor noise [N] (task-space ``f_e``; N·m for a joint task).
        seed: Seed of ``numpy.random.default_rng``, an integer ≥ 0.
    """

    q_rad: float = 0.0
    dq_rad_s: float = 0.0
    theta_rad: float = 0.0
    dtheta_rad_s: float = 0.0
    force_N: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        for key in ("q_rad", "dq_rad_s", "theta_rad", "dtheta_rad_s", "force_N"):
            object.__setattr__(self, key, positive(f"NoiseConfig.{key}", getattr(self, key), allow_zero=True))
        integer("NoiseConfig.seed", self.seed, 0)

    @property
    def is_zero(self) -> bool:
        """Whether every standard deviation is zero."""
        return not any((self.q_rad, self.dq_rad_s, self.theta_rad, self.dtheta_rad_s, self.force_N))
