"""Robustness harness (sea_hri.app.robustness): unit tests, and the two-link matrix against what was measured.

The matrix test runs each case of ``two_link_matrix()`` (144 closed-loop runs of 18 s through the driver-level
sensor effects, ~10 s each) and bounds its figures at about twice what ``benchmarks/robustness.py`` measured
(:data:`MEASURED_FILE`). The corners and the true-model case (``two_link_corners()``, 9 cases) always run; the
other 135 are marked ``matrix`` and run with ``pytest --matrix`` (about 25 min on one core).
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from sea_hri import load_robot
from sea_hri.app.robustness import (
    STIFFNESS_TOLERANCE,
    CaseResult,
    Limits,
    RobustnessCase,
    SensorEffects,
    _setup,
    calibration_for,
    case_gains,
    format_table,
    initial_link_estimate,
    panda_matrix,
    run_case,
    two_link_corners,
    two_link_matrix,
    violations,
)
from sea_hri.control import Gains
from sea_hri.control.gains import check_gains
from sea_hri.core.errors import ConfigError
from sea_hri.model.regressor import Regressors, true_parameters
from sea_hri.sim.simulation import simulate

#: Figures of every two-link case as measured by ``python benchmarks/robustness.py --robot two_link --json
#: tests/data/robustness_two_link.json`` (sensor effects on). The matrix test bounds each case at about twice
#: what was measured (plus a small floor), so a change that makes any case markedly worse fails.
MEASURED_FILE = Path(__file__).parent / "data" / "robustness_two_link.json"
MEASURED: dict[str, dict[str, float | None]] = json.loads(MEASURED_FILE.read_text()) if MEASURED_FILE.exists() else {}

#: The same matrix with the paper's V-A gains but ``K_q = 8`` (``python benchmarks/robustness.py --robot two_link
#: --set-gain K_q=8 --json tests/data/robustness_two_link_kq8.json``): the gains for these sensors
#: (docs/robustness.md), with the default engagement (the capture starting at ``ω_p = 5`` rad/s).
KQ8_GAINS = Gains(K_q=8.0)
MEASURED_KQ8_FILE = Path(__file__).parent / "data" / "robustness_two_link_kq8.json"
MEASURED_KQ8: dict[str, dict[str, float | None]] = json.loads(MEASURED_KQ8_FILE.read_text())

#: The same matrix with the gains ``sea-hri tune --stiffness-tolerance 0.2`` designs for each case's controller
#: (``python benchmarks/robustness.py --robot two_link --gains tuned --json``
#: ``tests/data/robustness_two_link_tuned.json``).
MEASURED_TUNED_FILE = Path(__file__).parent / "data" / "robustness_two_link_tuned.json"
MEASURED_TUNED: dict[str, dict[str, float | None]] = json.loads(MEASURED_TUNED_FILE.read_text())

#: (factor, floor) of the bound on each figure: ``value <= factor · measured + floor``.
MARGINS: dict[str, tuple[float, float]] = {
    "saturated_steps": (2.0, 5.0),
    "push_peak_Nm": (2.0, 1.0),
    "push_step_Nm": (2.0, 0.5),
    "yield_s": (1.0, 0.005),
    "release_peak_Nm": (2.0, 1.0),
    "release_step_Nm": (2.0, 0.5),
    "back_s": (2.0, 0.5),
    "max_e_o_rad": (2.0, 0.005),
}

CORNERS = {c.label for c in two_link_corners()}


def _matrix_params(default: set[str] = CORNERS) -> list:
    """Every case of the matrix; those not in ``default`` marked ``slow`` and ``matrix`` (run with --matrix)."""
    return [
        pytest.param(c, id=c.label, marks=() if c.label in default else (pytest.mark.slow, pytest.mark.matrix))
        for c in two_link_matrix()
    ]


# --- unit tests of the harness ------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "kwargs",
    [
        {"wrong": "inertia"},
        {"robot": "ur5"},
        {"psi_q_fraction": -0.1},
        {"psi_theta_fraction": -1.0},
        {"psi_q_fraction": math.nan},
        {"D_q": -0.5},
        {"K_factor": 0.0},
        {"duration_s": 10.0},  # before the release at 11.6 s
        {"sensors": "off"},
    ],
)
def test_case_validation(kwargs):
    with pytest.raises(ConfigError):
        RobustnessCase(**kwargs)


@pytest.mark.parametrize(
    "kwargs",
    [{"latency_cycles": 4}, {"latency_cycles": 1.0}, {"noise_q_rad": -1e-5}, {"dq_source": "x"}, {"quantise": 1}],
)
def test_sensor_effects_validation(kwargs):
    with pytest.raises(ConfigError):
        SensorEffects(**kwargs)


def test_sensor_effects_off():
    off = SensorEffects.off()
    assert off.is_off and not SensorEffects().is_off
    assert off.latency_cycles == 0 and not off.quantise and off.dq_source == "plant"
    assert RobustnessCase(sensors=off).label.endswith(", sensors off")


def test_label():
    case = RobustnessCase(psi_q_fraction=0.5, psi_theta_fraction=0.0, D_q=0.5, K_factor=0.8)
    assert case.label == "psi_q=0.5 all, psi_th=0, D_q=0.5, K x0.8"
    assert RobustnessCase("panda").label.startswith("panda: ")
    assert RobustnessCase().duration == 18.0 and RobustnessCase("panda").duration == 8.0


@pytest.mark.parametrize("name", ["two_link", "panda"])
def test_initial_estimates(name, two_link, panda):
    robot = {"two_link": two_link, "panda": panda}[name]
    psi = true_parameters(robot)
    pi = Regressors(robot).p_inertial
    fr = slice(pi, pi + robot.n)
    np.testing.assert_array_equal(initial_link_estimate(robot, 0.5, "all"), 0.5 * psi)
    g = initial_link_estimate(robot, 0.5, "gravity")
    np.testing.assert_array_equal(g[:pi], 0.5 * psi[:pi])
    np.testing.assert_array_equal(g[pi:], psi[pi:])  # friction (and armature) true
    f = initial_link_estimate(robot, 1.5, "friction")
    np.testing.assert_array_equal(f[fr], 1.5 * psi[fr])
    np.testing.assert_array_equal(
        np.delete(f, np.arange(pi, pi + robot.n)), np.delete(psi, np.arange(pi, pi + robot.n))
    )


def test_setup_builds_the_case():
    case = RobustnessCase(psi_q_fraction=0.5, wrong="gravity", psi_theta_fraction=0.0, D_q=10.0, K_factor=1.2)
    s = _setup(case, {"composite_every": 2}, None)
    ctl = s.controller
    np.testing.assert_allclose(s.robot.sea.D_q, [10.0, 10.0])
    np.testing.assert_allclose(ctl.K, 1.2 * np.asarray(s.robot.sea.K))
    np.testing.assert_allclose(ctl.psi_q0, initial_link_estimate(s.robot, 0.5, "gravity"))
    np.testing.assert_allclose(ctl.psi_theta0, [0.0, 0.0])
    np.testing.assert_allclose(ctl.psi_q_true, true_parameters(s.robot))
    assert ctl.config.command_latency_cycles == 1 and ctl.config.allow_unstable_gains
    assert ctl.config.D_q_lower_bound == 10.0 and ctl.config.composite_every == 2


@pytest.mark.slow
def test_panda_keeps_damped_over_the_whole_circle():
    """26 s of the Panda run (true model, no sensor effects): past 18 s the circle brings joints 1 and 3 near
    alignment, where the ``β = 500`` gains burst to the torque limit (1569 saturated steps, per-step ``|Δτ|``
    304 N·m); ``panda_gains`` (``β = 1000``) stay smooth: measured no saturation and at most 0.113 N·m per
    step over 6-26 s, the release step 3.24 N·m."""
    r = run_case(RobustnessCase("panda", sensors=SensorEffects.off(), duration_s=26.0))
    assert r.trace is not None
    late = r.trace.t[1:] > 6.0
    step = float(np.abs(np.diff(r.trace.tau, axis=0))[late].max())
    print(f"panda 26 s: saturated {r.saturated_steps}, per-step |dtau| over 6-26 s {step:.3f} N·m")
    assert r.saturated_steps == 0 and r.diverged_at_s is None
    assert step < 0.23
    assert r.release_step_Nm < 6.5


def test_panda_calibration_matches_the_robot(panda):
    cal = calibration_for(panda)  # check_stiffness inside
    np.testing.assert_allclose(cal.stiffness, panda.sea.K)
    assert np.all(cal.torque_from_raw(np.full(panda.n, 3000)) >= panda.sea.tau_max)


def test_matrix_sizes():
    cases = two_link_matrix()
    assert len(cases) == (4 + 4) * 2 * 3 * 3 == 144
    assert len({c.label for c in cases}) == 144  # ids are unique
    assert CORNERS <= {c.label for c in cases} and len(CORNERS) == 9
    assert len(panda_matrix()) == 4 and all(not c.sensors.is_off for c in panda_matrix())


def _result(**figures) -> CaseResult:
    base = dict(
        case=RobustnessCase(),
        diverged_at_s=None,
        saturated_steps=0,
        push_peak_Nm=20.0,
        push_step_Nm=4.0,
        yield_s=0.04,
        release_peak_Nm=17.0,
        release_step_Nm=0.6,
        back_s=1.7,
        max_e_o_rad=0.01,
        final_error_m=1e-5,
        human_phase_drift_m=0.6,
        wall_s=7.0,
    )
    base.update(figures)
    return CaseResult(**base)


def test_violations_and_table():
    ok = _result()
    assert ok.violations(Limits()) == []
    bad = _result(release_step_Nm=74.0, back_s=None, saturated_steps=3, diverged_at_s=12.8)
    v = bad.violations(Limits())
    assert len(v) == 4 and any(s.startswith("release_step_Nm") for s in v) and any("back_s" in s for s in v)
    assert bad.violations(Limits.for_robot("panda")) == [
        "diverged at 12.800 s",
        "saturated 3 steps",
        "release_step_Nm = 74 > 5 N·m",
    ]
    table = format_table([ok, bad])
    assert "74.000*" in table and "never*" in table and "1 with violations" in table
    assert "worst case per figure" in table


# --- the driver path with the sensor effects off is the simulator -----------------------------------------------
@pytest.fixture(scope="module")
def true_model_off():
    case = RobustnessCase(sensors=SensorEffects.off())
    harness = run_case(case)
    s = _setup(case, None, None)
    log = simulate(s.plant, s.controller, s.human, case.duration)
    return harness, log


def test_sensors_off_reproduces_simulate(true_model_off):
    r, log = true_model_off
    assert not r.diverged and not log.diverged
    assert r.trace is not None and r.trace.t.size == log.t.size
    # Not bit-identical: the driver forms τ_o = K (θ − q), the plant K θ − K q (one dot product), so the
    # torques differ by rounding, ~1e-11 N·m over 18 s; the figures agree to far better than 1e-6.
    np.testing.assert_allclose(r.trace.tau, log.tau, rtol=0, atol=1e-8)
    np.testing.assert_array_equal(r.trace.w, log.w)
    t = log.t
    s = t >= 11.6 - 0.05
    assert r.release_peak_Nm == pytest.approx(float(np.abs(log.tau[s]).max()), rel=1e-6)
    s = (t >= 8.5 - 0.05) & (t < 9.5)
    assert r.push_peak_Nm == pytest.approx(float(np.abs(log.tau[s]).max()), rel=1e-6)
    assert r.final_error_m == pytest.approx(float(np.linalg.norm(log.x[-1] - log.x_d[-1])), rel=1e-6)


# --- the matrix ---------------------------------------------------------------------------------------------
def _check_against_measured(case: RobustnessCase, r: CaseResult, measured: dict[str, float | None] | None) -> None:
    """``r`` within :data:`MARGINS` of what was measured, and missing no issue limit the measured run met."""
    assert measured is not None, f"{case.label}: not in the measured file (rerun the benchmark with --json)"
    assert (r.diverged_at_s is None) == (measured["diverged_at_s"] is None), f"diverged at {r.diverged_at_s} s"
    failed = []
    for name, (factor, floor) in MARGINS.items():
        value, ref = getattr(r, name), measured[name]
        if ref is None:  # e.g. never back on the path within the run: nothing to bound
            continue
        if value is None or not math.isfinite(value) or value > factor * ref + floor:
            failed.append(f"{name} = {value!r} > {factor:g} × {ref!r} + {floor:g}")
    assert not failed, "; ".join(failed)
    # A case that met every limit with a 20 % margin must still meet every limit (nearer the limits, the 2x
    # bounds above decide: the loop is lightly damped, and a rounding-level change may move a figure by more).
    # The yield keeps its limit: it is set by the weight shaper alone (43 ms in every case).
    limits = Limits.for_robot(case.robot)
    tight = dataclasses.replace(
        limits, **{k: 0.8 * v for k, v in dataclasses.asdict(limits).items() if isinstance(v, float) and k != "yield_s"}
    )
    if not violations(measured, tight):
        assert not r.violations(limits), f"met every limit when measured, now: {r.violations(limits)}"


@pytest.mark.parametrize("case", _matrix_params())
def test_matrix_case(case):
    _check_against_measured(case, run_case(case), MEASURED.get(case.label))


#: The cases of the ``K_q = 8`` matrix in the default suite (one per mechanism, to keep CI short): the
#: start-up sag from half the parameters, the capture from 150 % estimates, the true model; the rest with --matrix.
KQ8_DEFAULT = {
    "psi_q=0.5 all, psi_th=0, D_q=0.5, K x0.8",
    "psi_q=1.5 all, psi_th=0, D_q=0.5, K x0.8",
    "psi_q=1 all, psi_th=1, D_q=2.5, K x1",
}


@pytest.mark.parametrize("case", _matrix_params(KQ8_DEFAULT))
def test_matrix_case_kq8(case):
    """``K_q = 8``, sensor effects on (docs/robustness.md: 133 of 144 cases meet every limit, none saturates; the
    capture starting at ``ω_p = 5`` rad/s keeps the push step from 150 % estimates at 9.70 N·m, 22.6 without it)."""
    r = run_case(case, gains=KQ8_GAINS)
    _check_against_measured(case, r, MEASURED_KQ8.get(case.label))


#: The cases of the tuned matrix in the default suite (each with its own design): the start-up sag from half
#: the parameters on the least damped arm, the capture from 150 % estimates with the stiffness 20 % high, the
#: true model; the rest with --matrix.
TUNED_DEFAULT = {
    "psi_q=0.5 all, psi_th=0, D_q=0.5, K x0.8",
    "psi_q=1.5 all, psi_th=0, D_q=0.5, K x1.2",
    "psi_q=1 all, psi_th=1, D_q=2.5, K x1",
}


@pytest.mark.parametrize("case", _matrix_params(TUNED_DEFAULT))
def test_matrix_case_tuned(case):
    """The gains designed for what the case's controller knows (docs/robustness.md: 136 of 144 cases meet every
    limit with the sensor effects on, one diverges). The design meets (34)/(62) for the case's ``D_q`` at the
    stiffest plant the tolerance allows for the controller's ``K``."""
    result = case_gains(case)
    K_ctl = case.K_factor * np.asarray(load_robot("two_link").sea.K)
    assert result.ok and result.noise_ok
    assert check_gains(result.gains, K_ctl / (1.0 - STIFFNESS_TOLERANCE), case.D_q).ok
    r = run_case(case, gains=result.gains)
    _check_against_measured(case, r, MEASURED_TUNED.get(case.label))
