"""The scenario keys a sweep of the robustness matrix needs: ``estimates.psi_q_wrong``, ``estimates.K_fraction``;
and a point of ``sweeps/robustness.toml`` gives the figures of the matrix's own run of that case."""

from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np
import pytest

from sea_hri.app.robustness import RobustnessCase, SensorEffects, initial_link_estimate, run_case
from sea_hri.core.errors import ConfigError
from sea_hri.model.regressor import Regressors, true_parameters
from sea_hri.scenario import build, parse_scenario
from sea_hri.sweep.run import run_point
from sea_hri.sweep.spec import load_sweep

ROOT = Path(__file__).resolve().parent.parent
DOC = {
    "robot": {"source": "two_link"},
    "initial": {"q0_rad": [0.5, 1.0]},
    "trajectory": {"kind": "circle", "center_m": [0.2, 0.4], "radius_m": 0.2, "omega_rad_s": 0.5},
    "simulation": {"duration_s": 1.0},
}


def setup_with(**estimates: object):
    doc = copy.deepcopy(DOC)
    doc["estimates"] = dict(estimates)
    return build(parse_scenario(doc))


@pytest.mark.parametrize("wrong", ["all", "gravity", "friction"])
def test_psi_q_wrong_scales_the_entries_the_matrix_scales(wrong: str) -> None:
    setup = setup_with(psi_q_fraction=0.5, psi_q_wrong=wrong)
    psi_true = true_parameters(setup.robot)
    psi0 = np.asarray(setup.controller.psi_q0)
    np.testing.assert_array_equal(psi0, initial_link_estimate(setup.robot, 0.5, wrong))
    p, n = Regressors(setup.robot).p_inertial, setup.robot.n
    changed = np.flatnonzero(psi0 != psi_true)
    expected = {
        "all": np.flatnonzero(psi_true != 0),
        "gravity": np.flatnonzero(psi_true[:p] != 0),
        "friction": p + np.flatnonzero(psi_true[p : p + n] != 0),
    }[wrong]
    np.testing.assert_array_equal(changed, expected)


def test_K_fraction_is_the_controllers_K_only() -> None:
    setup = setup_with(K_fraction=0.8)
    K = np.asarray(setup.robot.sea.K)
    np.testing.assert_array_equal(np.asarray(setup.plant.robot.sea.K), K)
    np.testing.assert_allclose(np.asarray(setup.controller.robot.sea.K), 0.8 * K)
    default = setup_with()
    np.testing.assert_array_equal(np.asarray(default.controller.robot.sea.K), K)


@pytest.mark.parametrize(
    ("estimates", "key"),
    [({"psi_q_wrong": "mass"}, "estimates.psi_q_wrong"), ({"K_fraction": 0.0}, "estimates.K_fraction")],
)
def test_bad_values_name_the_key(estimates: dict, key: str) -> None:
    doc = copy.deepcopy(DOC)
    doc["estimates"] = estimates
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        parse_scenario(doc)


def test_psi_q_wrong_is_refused_for_a_baseline() -> None:
    doc = copy.deepcopy(DOC)
    doc["estimates"] = {"psi_q_wrong": "gravity"}
    doc["controller"] = {"kind": "impedance_switch"}
    with pytest.raises(ConfigError, match=r"estimates\.psi_q_wrong") as info:
        build(parse_scenario(doc))
    assert info.value.key == "estimates.psi_q_wrong"


@pytest.mark.slow
@pytest.mark.parametrize(
    "inputs",
    [(1.5, "all", 0.0, 10.0, 1.2), (0.5, "gravity", 1.0, 0.5, 0.8)],
    ids=["psi1.5-all-Dq10-K1.2", "psi0.5-gravity-Dq0.5-K0.8"],
)
def test_a_robustness_sweep_point_is_the_matrix_case(inputs: tuple) -> None:
    """The sweep expresses the matrix's case by scenario keys: same push and release figures as run_case
    with the sensor effects off (at most 1.9e-12 relative apart: rounding; 12 s, the release at 11.6 s)."""
    spec = load_sweep(ROOT / "sweeps" / "robustness.toml")
    point = next(p for p in spec.points() if tuple(p.inputs.values()) == inputs)
    row = run_point(spec.base_doc, str(spec.base_path), {**point.overrides, "simulation.duration_s": 12.0})
    assert row["status"] == "ok", row["error"]
    f, wrong, th, d_q, k = inputs
    result = run_case(RobustnessCase("two_link", f, wrong, th, d_q, k, SensorEffects.off(), duration_s=12.0))
    pairs = {
        "push.peak_Nm": result.push_peak_Nm,
        "push.step_Nm": result.push_step_Nm,
        "push.yield_s": result.yield_s,
        "release.peak_Nm": result.release_peak_Nm,
        "release.step_Nm": result.release_step_Nm,
        "observer.max_abs_rad": result.max_e_o_rad,
        "saturated_steps": result.saturated_steps,
    }
    for column, expected in pairs.items():
        assert expected is not None and row[column] is not None, column
        # measured at most 1.9e-12 relative apart (the observer error of the gravity case), 7e-14 for the torques
        assert math.isclose(row[column], expected, rel_tol=5e-12, abs_tol=1e-15), (column, row[column], expected)
    assert row["diverged_at_s"] is None and result.diverged_at_s is None
