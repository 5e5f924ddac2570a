"""One sweep point: a row of the run's summary figures (the same numbers as ``sea-hri run``), never raising."""

from __future__ import annotations

import sys
from pathlib import Path

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from sea_hri.app.run import run_scenario
from sea_hri.sweep.run import FIGURES, META, STATUS_FAILED, STATUS_OK, push_window_s, run_point
from sea_hri.sweep.spec import scenario_of

BASE = Path(__file__).resolve().parent.parent / "scenarios" / "paper_fig6.toml"
DOC = tomllib.loads(BASE.read_text())


def test_a_point_is_a_row_of_the_summary_figures() -> None:
    overrides = {"simulation.duration_s": 0.3, "controller.gains.beta_per_s": 150.0}
    row = run_point(DOC, str(BASE), overrides)
    assert row["status"] == STATUS_OK and row["error"] is None
    assert set(row) == {c for c, _ in FIGURES} | set(META) - {"point_id", "index"}
    summary = run_scenario(scenario_of(DOC, BASE, overrides), write=False, progress=False).summary
    assert row["steps"] == summary["steps"] == 300
    assert row["torque.peak_abs_Nm"] == summary["torque"]["peak_abs_Nm"]
    assert row["torque.peak_step_Nm"] == summary["torque"]["peak_step_Nm"]
    assert row["tracking.before_push.rms"] == summary["tracking_error"]["phases"]["before_push"]["rms"]
    assert row["observer.max_abs_rad"] == summary["observer_error"]["max_abs_rad"]
    assert row["diverged"] is False and row["diverged_at_s"] is None
    assert row["tracking.human.rms"] is None  # no push within 0.3 s: that phase is not applicable
    assert row["push.peak_Nm"] is None  # the push window starts at 8.5 s, after the run
    assert row["task_wall_s"] >= row["wall_time_s"] > 0 and row["task_cpu_s"] > 0
    # another override, another run
    other = run_point(DOC, str(BASE), {"simulation.duration_s": 0.3, "controller.gains.beta_per_s": 100.0})
    assert other["torque.peak_step_Nm"] != row["torque.peak_step_Nm"]


def test_a_failing_point_is_a_row_not_an_exception() -> None:
    row = run_point(DOC, str(BASE), {"simulation.duration_s": 0.3, "controller.gains.beta_per_s": -1.0})
    assert row["status"] == STATUS_FAILED
    assert row["error"].startswith("ConfigError: ") and "controller.gains.beta_per_s" in row["error"]
    assert "Traceback" in row["traceback"]
    assert all(row[c] is None for c, _ in FIGURES)
    # an error of building (the gain vector has 3 entries for 2 joints), not of parsing
    row = run_point(DOC, str(BASE), {"simulation.duration_s": 0.3, "controller.gains.K_q_Nms_per_rad": [1.0] * 3})
    assert row["status"] == STATUS_FAILED and "controller.gains.K_q_Nms_per_rad" in row["error"]
    assert "build" in row["traceback"]


def test_the_push_window_of_a_scenario() -> None:
    assert push_window_s(scenario_of(DOC, BASE, {})) == (8.5, 11.6)
    assert push_window_s(scenario_of(DOC, BASE, {"human": {"kind": "none"}})) is None
