"""Short runs of each kind of scenario: log.npz keys and shapes, summary.json figures."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from sea_hri.app.run import run_scenario
from sea_hri.app.summary import json_safe
from sea_hri.scenario import load_scenario, parse_scenario

LOG_KEYS = ("t", "q", "dq", "theta", "dtheta", "theta_d", "tau", "e_o", "x", "x_d", "f_e", "w")

# the two-link arm with a fast circle, a ball on it and the virtual hand: the hand acts within 1.5 s
HAND_DOC = {
    "name": "two_link_hand",
    "robot": {"source": "two_link"},
    "initial": {"x0_m": [0.2, 0.6], "ik_seed_q_rad": [0.8, 1.2]},
    "trajectory": {"kind": "circle", "center_m": [0.2, 0.4], "radius_m": 0.2, "omega_rad_s": 1.5},
    "controller": {"kind": "proposed", "intent": {"measure": "force", "R_N": 2.0, "kappa": 0.7}},
    "human": {
        "kind": "virtual_hand",
        "max_force_N": 30.0,
        "reaction_time_s": 0.1,
        "margin_m": 0.03,
        "zone_factor": 1.5,
        "detour_direction": [1.0, 0.0],
    },
    "obstacles": [
        {"name": "ball", "shape": "sphere", "radius_m": 0.03, "position_m": [0.4, 0.0, 0.4], "appears_at_s": 0.1}
    ],
    "simulation": {"duration_s": 2.0, "control_rate_hz": 1000.0, "plant_dt_s": 1e-3},
}


def check_log(path: Path, n: int, m: int, steps: int) -> dict[str, np.ndarray]:
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    assert set(LOG_KEYS) <= set(arrays)
    assert arrays["t"].shape == (steps,) and arrays["w"].shape == (steps,)
    for key in ("q", "dq", "theta", "dtheta", "theta_d", "tau", "e_o"):
        assert arrays[key].shape == (steps, n), key
    for key in ("x", "x_d", "f_e"):
        assert arrays[key].shape == (steps, m), key
    np.testing.assert_allclose(np.diff(arrays["t"]), arrays["t"][1] - arrays["t"][0], rtol=1e-9)
    return arrays


def check_summary(path: Path) -> dict:
    summary = json.loads(path.read_text())
    for key in (
        "scenario",
        "robot",
        "controller",
        "diverged",
        "diverged_at_s",
        "wall_time_s",
        "steps",
        "tracking_error",
        "torque",
        "observer_error",
        "human",
        "clearance",
    ):
        assert key in summary, key
    phases = summary["tracking_error"]["phases"]
    assert set(phases) == {"before_push", "human", "after_release"}
    for key in ("peak_abs_Nm", "peak_step_Nm", "peak_abs_per_joint_Nm", "peak_step_per_joint_Nm"):
        assert key in summary["torque"]
    return summary


@pytest.mark.parametrize(
    "name, duration, n, m",
    [
        ("paper_fig6", 0.3, 2, 2),
        ("paper_fig9", 0.3, 2, 2),
        ("paper_fig14", 0.3, 1, 1),
        ("paper_exp3", 0.3, 1, 1),
    ],
)
def test_short_run_of_each_kind(tmp_path: Path, name: str, duration: float, n: int, m: int) -> None:
    scenario = load_scenario(name).with_duration(duration)
    result = run_scenario(scenario, tmp_path / name)
    steps = int(round(duration * scenario.simulation.control_rate_hz))
    arrays = check_log(tmp_path / name / "log.npz", n, m, steps)
    summary = check_summary(tmp_path / name / "summary.json")
    assert summary["steps"] == steps and summary["diverged"] is False
    assert (tmp_path / name / "scenario.toml").read_text() == scenario.path.read_text()
    # figures recomputed from the log
    err = np.linalg.norm(arrays["x"] - arrays["x_d"], axis=1)
    assert summary["tracking_error"]["max"] == pytest.approx(err.max())
    assert summary["torque"]["peak_abs_Nm"] == pytest.approx(np.abs(arrays["tau"]).max())
    assert summary["torque"]["peak_step_Nm"] == pytest.approx(np.abs(np.diff(arrays["tau"], axis=0)).max())
    assert summary["observer_error"]["max_abs_rad"] == pytest.approx(np.abs(arrays["e_o"]).max())
    assert summary["clearance"] is None
    assert result.summary["controller"] == scenario.controller.kind


def test_phases_of_the_paper_push(tmp_path: Path) -> None:
    """Fig. 6 truncated after the push: the three phases and the return to the path."""
    scenario = parse_scenario(
        {
            "robot": {"source": "two_link"},
            "initial": {"x0_m": [0.2, 0.6], "ik_seed_q_rad": [0.8, 1.2]},
            "trajectory": {"kind": "circle", "center_m": [0.2, 0.4], "radius_m": 0.2, "omega_rad_s": 0.5},
            "human": {"kind": "ramp_hold", "t1_s": 0.5, "t2_s": 1.0, "ramp_s": 0.004, "magnitude_N": [5.0, 5.0]},
            "simulation": {"duration_s": 4.0, "control_rate_hz": 1000.0, "plant_dt_s": 1e-3},
            "report": {"path_tolerance_m": 0.01},
        },
        name="push",
    )
    result = run_scenario(scenario, write=False)
    te = result.summary["tracking_error"]
    log = result.log
    human = log.w < 0.99
    assert te["first_push_s"] == pytest.approx(log.t[np.flatnonzero(human)[0]])
    assert 0.5 <= te["first_push_s"] < 0.52
    assert te["phases"]["before_push"]["t1_s"] < te["first_push_s"] <= te["phases"]["human"]["t0_s"]
    assert te["phases"]["human"]["max"] > 0.05  # pushed off the path
    assert te["release_s"] == pytest.approx(log.t[np.flatnonzero(human)[-1]]) and te["release_s"] > 1.0
    err = np.linalg.norm(log.x - log.x_d, axis=1)
    back = te["back_on_path_at_s"]
    assert back is not None and te["back_on_path_after_s"] == pytest.approx(back - te["release_s"])
    assert np.all(err[log.t >= back] < 0.01) and err[log.t < back][-1] >= 0.01
    assert te["phases"]["human"]["t1_s"] == te["release_s"] < te["phases"]["after_release"]["t0_s"]


def test_virtual_hand_run_reports_clearance_and_force(tmp_path: Path) -> None:
    scenario = parse_scenario(HAND_DOC)
    result = run_scenario(scenario, tmp_path / "hand", plot=True)
    summary = check_summary(tmp_path / "hand" / "summary.json")
    check_log(tmp_path / "hand" / "log.npz", 2, 2, 2000)
    assert summary["human"]["grasp_windows_s"], "the hand grasped"
    assert 0.0 < summary["human"]["peak_force"] <= 30.0 + 1e-9
    cl = summary["clearance"]
    assert cl["link"] in ("link1_0", "link2_0") and cl["obstacle"] == "ball"
    with np.load(tmp_path / "hand" / "clearance.npz") as data:
        series = data["clearance_m"]
        assert series.shape == (2000,)
        assert np.isinf(series[:100]).all()  # before the ball appears
        assert np.isfinite(series[100::10]).all()  # every 10th step (report.clearance_stride default)
        assert cl["min_m"] <= np.min(series) < cl["min_m"] + 0.01  # exact minimum over every step
    assert (tmp_path / "hand" / "clearance.png").stat().st_size > 0
    assert result.clearance is not None


def test_divergence_is_reported(tmp_path: Path) -> None:
    scenario = load_scenario("paper_fig14").with_duration(0.5)
    # B = 0.05 kg m^2: K_theta T / B = 2.4 > 2, the sampled rotor loop of the baseline is unstable
    scenario = dataclasses.replace(
        scenario,
        robot=dataclasses.replace(scenario.robot, sea_defaults=(("rotor_inertia_kgm2", 0.05),)),
        controller=dataclasses.replace(scenario.controller, saturate=False),
    )  # no motor limit either
    result = run_scenario(scenario, tmp_path / "div")
    summary = json.loads((tmp_path / "div" / "summary.json").read_text())
    assert summary["diverged"] is True and 0.0 < summary["diverged_at_s"] < 0.5
    assert result.diverged


def test_json_safe() -> None:
    assert json_safe({"a": [math.inf, -math.inf, math.nan, 1.0]}) == {"a": ["inf", "-inf", "nan", 1.0]}


def test_progress_bar_when_asked(capsys: pytest.CaptureFixture[str]) -> None:
    scenario = load_scenario("paper_fig14").with_duration(0.2)
    run_scenario(scenario, write=False, progress=True)
    assert "step" in capsys.readouterr().err  # tqdm writes to stderr
    run_scenario(scenario, write=False, progress=None)  # not a terminal under pytest: no bar
    assert capsys.readouterr().err == ""


def _collision_doc(allow: bool | None) -> dict:
    doc = json.loads(json.dumps(HAND_DOC))
    doc["obstacles"] = [  # a ball around the end effector at the start (x0 = (0.2, 0.6), plane y = 0)
        {"name": "at_hand", "shape": "sphere", "radius_m": 0.05, "position_m": [0.2, 0.0, 0.6]}
    ]
    doc["human"] = {"kind": "none"}
    doc["simulation"]["duration_s"] = 0.01
    if allow is not None:
        doc["simulation"]["allow_start_in_collision"] = allow
    return doc


def test_start_in_collision_is_an_error_naming_link_and_obstacle(tmp_path: Path) -> None:
    from sea_hri.core.errors import ConfigError

    for allow in (None, False):
        with pytest.raises(ConfigError, match=r"starts in collision: link '.+' is inside obstacle 'at_hand'") as info:
            run_scenario(parse_scenario(_collision_doc(allow)), tmp_path / "r", progress=False)
        assert "allow_start_in_collision = true" in str(info.value)
        assert not (tmp_path / "r").exists()  # refused before anything ran
    result = run_scenario(parse_scenario(_collision_doc(True)), tmp_path / "ok", progress=False)
    assert result.summary["clearance"]["collision"] and len(result.log.t) == 10
    # an obstacle that appears later is not a start collision
    doc = _collision_doc(None)
    doc["obstacles"][0]["appears_at_s"] = 0.005
    assert run_scenario(parse_scenario(doc), tmp_path / "late", progress=False).summary["clearance"]["collision"]


def test_stop_on_sigint_keeps_the_steps_done(tmp_path: Path) -> None:
    import os
    import signal

    from sea_hri.app.run import StopOnSigint

    scenario = parse_scenario(HAND_DOC)

    def interrupt_at_step_200(k: int, *_: object) -> None:
        if k == 199:
            os.kill(os.getpid(), signal.SIGINT)  # delivered to this (the main) thread, handled at once

    before = signal.getsignal(signal.SIGINT)
    with StopOnSigint() as stop:
        assert signal.getsignal(signal.SIGINT) is not before
        result = run_scenario(scenario, tmp_path, progress=False, callback=interrupt_at_step_200, stop=stop)
    assert signal.getsignal(signal.SIGINT) is before  # restored
    assert result.interrupted and len(result.log.t) == 200
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["interrupted"] is True and summary["steps_done"] == 200 and summary["steps_planned"] == 2000
    with np.load(tmp_path / "log.npz") as log:
        assert log["t"].shape == (200,)
    assert not list(tmp_path.glob(".*.tmp"))  # the atomic write left no temporary file
    # without a SIGINT nothing is marked
    with StopOnSigint() as stop:
        result = run_scenario(scenario.with_duration(0.05), tmp_path / "b", progress=False, stop=stop)
    assert not result.interrupted and "interrupted" not in result.summary


def test_cli_sigint_writes_what_ran_and_exits_130(tmp_path: Path) -> None:
    """A real process and a real signal: Ctrl-C in the middle of `sea-hri run`."""
    import os
    import signal
    import subprocess
    import sys

    out = tmp_path / "run"
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]))
    proc = subprocess.Popen(
        [sys.executable, "-m", "sea_hri", "run", "paper_fig6", "--duration", "100", "--out", str(out), "--no-progress"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    assert proc.stderr is not None
    line = proc.stderr.readline()  # printed once Ctrl-C is handled (before the first step)
    assert "Ctrl-C stops it" in line, line
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 130, stderr
    assert "interrupted at t =" in stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] is True and 1 <= summary["steps_done"] < summary["steps_planned"] == 100000
    with np.load(out / "log.npz") as log:
        assert log["t"].shape == (summary["steps_done"],) and log["q"].shape == (summary["steps_done"], 2)
    assert "simulated" in stdout  # the summary of what ran is printed
