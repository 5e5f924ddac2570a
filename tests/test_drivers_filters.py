"""Filtered difference q -> q': exact on ramps, first-order lag 1/ω_c on slow sinusoids, skipped samples."""

import math

import numpy as np
import pytest

from sea_hri.core.errors import ConfigError
from sea_hri.drivers.filters import DifferenceFilter


def test_ramp_converges_to_its_slope():
    f = DifferenceFilter(2, 1e-3, 30.0)
    f.reset(np.zeros(2))
    v = np.array([0.7, -2.0])
    for k in range(1, 400):
        out = f.update(v * k * 1e-3)
    np.testing.assert_allclose(out, v, rtol=1e-9)


def test_skipped_samples_use_the_elapsed_time():
    a, b = DifferenceFilter(1, 1e-3, 30.0), DifferenceFilter(1, 1e-3, 30.0)
    a.reset(np.zeros(1))
    b.reset(np.zeros(1))
    for k in range(1, 301):
        a.update(np.array([0.5 * k * 1e-3]))
        if k % 3 == 0:
            b.update(np.array([0.5 * k * 1e-3]), steps=3)
    assert b.update(np.array([0.5 * 303e-3]), steps=3)[0] == pytest.approx(0.5, rel=1e-9)


def test_sinusoid_matches_the_discrete_transfer_function_and_the_continuous_one_at_low_frequency():
    """H(z) = (1 − a)(1 − z⁻¹) / (T (1 − a z⁻¹)), a = exp(−ω_c T): steady state of sin(ωt) is |H| sin(ωt + ∠H)."""
    T, fc, w = 1e-3, 30.0, 2 * math.pi * 2.0
    f = DifferenceFilter(1, T, fc)
    ts = np.arange(0, 3, T)
    f.reset(np.zeros(1), np.array([w]))
    out = np.array([f.update(np.array([math.sin(w * t)]))[0] for t in ts[1:]])
    a = math.exp(-2 * math.pi * fc * T)
    z1 = np.exp(-1j * w * T)
    H = (1 - a) * (1 - z1) / (T * (1 - a * z1))
    t_eval = ts[1:][-500:]
    np.testing.assert_allclose(out[-500:], abs(H) * np.sin(w * t_eval + np.angle(H)), atol=1e-9 * w)
    Hc = 1j * w / (1 + 1j * w / (2 * math.pi * fc))  # the continuous s ω_c / (s + ω_c)
    assert abs(H - Hc) / abs(Hc) < 0.02


def test_bad_cutoff():
    with pytest.raises(ConfigError, match="velocity_cutoff_hz"):
        DifferenceFilter(1, 1e-3, 0.0)
