"""Online stiffness estimate (sea_hri.control.stiffness) and what it does in the closed loop."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sea_hri.app.robustness import RobustnessCase, SensorEffects, run_case
from sea_hri.control import ControllerConfig
from sea_hri.control.stiffness import StiffnessEstimator
from sea_hri.core.errors import ConfigError

DT = 1e-3


def _run(est: StiffnessEstimator, K_true: np.ndarray, deflections: np.ndarray, noise: float = 0.0) -> np.ndarray:
    rng = np.random.default_rng(0)
    out = np.zeros((len(deflections), K_true.size))
    for k, d in enumerate(deflections):
        tau_o = K_true * d + (rng.normal(0.0, noise, K_true.size) if noise else 0.0)
        out[k] = est.update(d, tau_o)
    return out


def test_converges_to_the_true_stiffness_at_the_rate_of_its_memory():
    K0 = np.array([50.0, 2000.0])
    K_true = np.array([40.0, 2400.0])  # 20 % low and 20 % high
    est = StiffnessEstimator(K0, time_constant_s=0.5, floor_deflection_rad=1e-3, ratio=2.0, dt=DT)
    t = np.arange(0.0, 3.0, DT)
    d = np.stack([0.2 + 0.05 * np.sin(t), 0.015 + 0.0 * t], axis=1)  # loaded springs (gravity)
    K = _run(est, K_true, d, noise=5e-3)
    # at 0.1 s the prior (worth 1 mrad of deflection) is already outweighed by the data
    assert np.all(np.abs(K[100] / K_true - 1.0) < 2e-3)
    assert np.all(np.abs(K[-1] / K_true - 1.0) < 2e-4)
    np.testing.assert_allclose(est.K_inv, 1.0 / est.K)


def test_no_information_keeps_the_configured_stiffness():
    K0 = np.array([50.0, 50.0])
    est = StiffnessEstimator(K0, 0.5, 1e-3, 2.0, DT)
    # unloaded springs: deflection at the noise level only -> the prior decides
    rng = np.random.default_rng(1)
    for _ in range(3000):
        d = rng.normal(0.0, 1e-5, 2)
        est.update(d, 40.0 * d + rng.normal(0.0, 5e-4, 2))
    # the data weigh (1e-5)² against the prior's (1e-3)² · ... : 5 % of the fit, i.e. 1 % of the way to 40
    # (measured 0.99 % and 1.10 %); a fit without the prior would sit at 40 ± noise
    assert np.all(np.abs(est.K / K0 - 1.0) < 0.022)


def test_same_stiffness_as_configured_is_kept_to_rounding():
    K0 = np.array([50.0, 123.4])
    est = StiffnessEstimator(K0, 0.5, 1e-3, 2.0, DT)
    t = np.arange(0.0, 1.0, DT)
    K = _run(est, K0, np.stack([0.1 * np.sin(3 * t), 0.3 * np.cos(t)], axis=1))
    assert np.max(np.abs(K / K0 - 1.0)) < 1e-13


def test_estimate_is_bounded_by_the_ratio_and_resets():
    K0 = np.array([50.0])
    est = StiffnessEstimator(K0, 0.1, 1e-3, 1.5, DT)
    _run(est, np.array([500.0]), np.full((500, 1), 0.1))
    assert est.K[0] == pytest.approx(75.0)
    _run(est, np.array([1.0]), np.full((500, 1), 0.1))
    assert est.K[0] == pytest.approx(50.0 / 1.5)
    est.reset()
    assert est.K[0] == 50.0 and est.K_inv[0] == pytest.approx(0.02)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"K0": np.array([50.0, 0.0])},
        {"K0": np.array([math.nan])},
        {"time_constant_s": 0.0},
        {"floor_deflection_rad": -1e-3},
        {"ratio": 1.0},
    ],
)
def test_bad_settings_are_refused(kwargs):
    args = {"K0": np.array([50.0]), "time_constant_s": 0.5, "floor_deflection_rad": 1e-3, "ratio": 2.0, "dt": DT}
    args.update(kwargs)
    with pytest.raises(ConfigError):
        StiffnessEstimator(**args)


@pytest.mark.parametrize(
    "kwargs", [{"stiffness_time_constant_s": 0.0}, {"stiffness_ratio": 1.0}, {"stiffness_estimation": 1}]
)
def test_controller_config_validates_the_stiffness_keys(kwargs):
    with pytest.raises(ConfigError):
        ControllerConfig(**kwargs)


def test_printed_law_keeps_the_configured_stiffness():
    assert ControllerConfig.printed().stiffness_estimation is False


@pytest.mark.slow
def test_a_stiffness_20_percent_low_costs_nothing_with_the_estimate():
    """V-A two-link run (true model, D_q = 2.5, sensors off) with the controller's K at 0.8 of the plant's.

    Measured (``python tests/test_stiffness.py``): with the estimate, release peak 16.78 N·m and per-step
    0.675 N·m, push step 4.26 N·m, final error 0.007 mm, the K x1 figures; with the configured K
    only: release 302.9 / 37.2 N·m, final error 8.75 mm."""
    case = RobustnessCase(psi_q_fraction=1.0, D_q=2.5, K_factor=0.8, sensors=SensorEffects.off())
    est = run_case(case)
    fixed = run_case(case, controller={"stiffness_estimation": False})
    assert not est.diverged and est.saturated_steps == 0
    assert est.release_peak_Nm < 2.0 * 16.78 and est.release_step_Nm < 2.0 * 0.675
    assert est.push_step_Nm < 2.0 * 4.26
    assert fixed.release_peak_Nm > 0.5 * 302.9  # the term it tests: without it the release peaks
    assert est.final_error_m < 0.05e-3 < fixed.final_error_m


if __name__ == "__main__":
    case = RobustnessCase(psi_q_fraction=1.0, D_q=2.5, K_factor=0.8, sensors=SensorEffects.off())
    for name, ctl in (("estimated K", None), ("configured K", {"stiffness_estimation": False})):
        r = run_case(case, controller=ctl)
        print(
            f"{name}: release {r.release_peak_Nm:.2f} / {r.release_step_Nm:.3f} N·m, push step {r.push_step_Nm:.2f}"
            f" N·m, final error {r.final_error_m * 1e3:.3f} mm"
        )
