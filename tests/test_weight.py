"""Weight factor (9)-(10): values, band, derivatives against finite differences, limits."""

import math

import numpy as np
import pytest

from sea_hri.control.weight import WeightFactor, force_region
from sea_hri.core.errors import ConfigError

R, KAPPA = 2.0, 0.7


def printed_formula(f: np.ndarray, R: float, kappa: float) -> float:
    """(10) exactly as printed, evaluated literally."""
    h = float(f @ f) - R * R
    a = (kappa * R) ** 2 - R * R
    return 1.0 - min(0.0, min(0.0, h) ** 4 - a ** 4) ** 4 / a ** 16


def test_force_region_is_norm_squared_minus_radius_squared():
    assert force_region(np.array([3.0, 4.0]), 2.0) == pytest.approx(25.0 - 4.0)


@pytest.mark.parametrize("norm, expected", [(0.0, 1.0), (0.5, 1.0), (KAPPA * R, 1.0), (R, 0.0), (2.5, 0.0), (100.0, 0.0)])
def test_values_at_landmarks(norm, expected):
    w = WeightFactor(R, KAPPA)
    f = np.array([norm * 0.6, norm * 0.8])
    assert w(f) == pytest.approx(expected, abs=1e-12)


def test_matches_printed_formula_and_is_monotone_in_band():
    w = WeightFactor(R, KAPPA)
    norms = np.linspace(0.0, 3.0, 601)
    values = [w(np.array([r, 0.0])) for r in norms]
    printed = [printed_formula(np.array([r, 0.0]), R, KAPPA) for r in norms]
    np.testing.assert_allclose(values, printed, atol=1e-12)
    band = (norms > KAPPA * R) & (norms < R)
    assert np.all(np.diff(np.array(values)[band]) < 0)
    assert 0.0 < w(np.array([1.7, 0.0])) < 1.0


def test_derivatives_against_finite_differences():
    w = WeightFactor(R, KAPPA)
    eps = 1e-6
    for rho in np.linspace((KAPPA * R) ** 2 - 0.2, R * R + 0.2, 97):
        val, d1, d2 = w.of_norm_sq(rho)
        vp, d1p, _ = w.of_norm_sq(rho + eps)
        vm, d1m, _ = w.of_norm_sq(rho - eps)
        assert d1 == pytest.approx((vp - vm) / (2 * eps), abs=1e-6)
        assert d2 == pytest.approx((d1p - d1m) / (2 * eps), abs=1e-5)


def test_gradient_in_force_space_against_finite_differences():
    w = WeightFactor(R, KAPPA)
    rng = np.random.default_rng(0)
    for _ in range(20):
        f = rng.normal(size=2)
        f *= rng.uniform(KAPPA * R, R) / np.linalg.norm(f)
        val, grad = w.value_and_gradient(f)
        fd = np.array([(w(f + 1e-7 * e) - w(f - 1e-7 * e)) / 2e-7 for e in np.eye(2)])
        np.testing.assert_allclose(grad, fd, atol=1e-6)


def test_c2_at_band_edges():
    w = WeightFactor(R, KAPPA)
    for rho in ((KAPPA * R) ** 2, R * R):
        for side in (-1e-9, 1e-9):
            _, d1, d2 = w.of_norm_sq(rho + side)
            assert abs(d1) < 1e-6 and abs(d2) < 1e-3


def test_limits_reduce_to_robot_and_human_in_charge():
    f = np.array([3.0, -4.0])  # 5 N
    # R -> inf: always robot-in-charge (17)
    assert WeightFactor(math.inf, KAPPA)(f) == 1.0
    assert WeightFactor(1e6, KAPPA)(f) == 1.0
    # R -> 0: always human-in-charge (18) for any non-zero force
    assert WeightFactor(0.0, KAPPA)(f) == 0.0
    assert WeightFactor(1e-9, KAPPA)(np.array([1e-6, 0.0])) == 0.0
    assert WeightFactor(0.0, KAPPA)(np.zeros(2)) == 0.0


@pytest.mark.parametrize("R_, kappa", [(-1.0, 0.5), (float("nan"), 0.5), (2.0, 0.0), (2.0, 1.0)])
def test_bad_parameters_raise(R_, kappa):
    with pytest.raises(ConfigError):
        WeightFactor(R_, kappa)
