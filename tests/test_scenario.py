"""Scenario files: schema, validation (errors name the dotted key), shipped files, building."""

from __future__ import annotations

import copy
import dataclasses
import shutil
from pathlib import Path

import numpy as np
import pytest

from sea_hri.control import ControllerConfig
from sea_hri.core.errors import ConfigError
from sea_hri.model.ik import solve_ik
from sea_hri.model.kinematics import TaskKinematics
from sea_hri.model.loading import shipped_robots_dir
from sea_hri.model.regressor import true_parameters
from sea_hri.scenario import (
    Scenario,
    build,
    build_robot,
    initial_configuration,
    list_shipped_scenarios,
    load_scenario,
    parse_scenario,
    shipped_scenarios_dir,
)

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
REQUIRED = {
    "paper_fig6",
    "paper_fig6_printed",
    "paper_fig7_very_small",
    "paper_fig7_small",
    "paper_fig7_well_tuned",
    "paper_fig7_too_large",
    "paper_fig8",
    "paper_fig9",
    "paper_exp1",
    "paper_exp2",
    "paper_exp3",
    "paper_fig14",
    "panda_obstacle",
    "panda_no_sensor",
    "ur5_obstacle",
}

MINIMAL = {
    "robot": {"source": "two_link"},
    "trajectory": {"kind": "circle", "center_m": [0.2, 0.4], "radius_m": 0.2, "omega_rad_s": 0.5},
    "simulation": {"duration_s": 1.0},
}


def doc(**changes: object) -> dict:
    """MINIMAL with dotted-path changes, e.g. doc(**{"simulation.duration_s": 2.0})."""
    out = copy.deepcopy(MINIMAL)
    for path, value in changes.items():
        keys = path.split(".")
        table = out
        for key in keys[:-1]:
            table = table.setdefault(key, {})
        table[keys[-1]] = value
    return out


def error_of(document: dict) -> str:
    with pytest.raises(ConfigError) as info:
        parse_scenario(document)
    return str(info.value)


# -- shipped files ------------------------------------------------------------------------------
def test_required_scenarios_are_shipped() -> None:
    assert shipped_scenarios_dir() == SCENARIOS
    assert REQUIRED <= set(list_shipped_scenarios())


@pytest.mark.parametrize("name", sorted(REQUIRED))
def test_shipped_scenario_loads_validates_and_builds(name: str) -> None:
    path = SCENARIOS / f"{name}.toml"
    text = path.read_text()
    assert text.startswith("#"), "each file says in comments what it reproduces"
    scenario = load_scenario(path)
    assert scenario.name == name
    assert scenario.description
    setup = build(scenario)
    assert setup.q0.shape == (setup.robot.n,)
    assert setup.trajectory.m == setup.robot.m
    assert callable(setup.controller.step) and callable(setup.controller.reset)


def test_shipped_paper_numbers() -> None:
    fig6 = load_scenario("paper_fig6")
    assert fig6.simulation.control_rate_hz == 1000.0 and fig6.simulation.plant_dt_s == 1e-4
    assert fig6.simulation.integrator == "rk4"
    push = fig6.human.pushes[0]
    assert (push.t1_s, push.t2_s, push.ramp_s, push.magnitude) == (8.5, 11.6, 0.004, (5.0, 5.0))
    assert fig6.initial.x0 == (0.19, 0.7)
    exp = {n: load_scenario(n).controller for n in ("paper_exp1", "paper_exp2", "paper_exp3")}
    assert [exp[n].R for n in sorted(exp)] == [14.3, 1e-6, 1.17]
    assert exp["paper_exp3"].kappa == 0.67 and all(c.intent == "tau_o" for c in exp.values())
    assert load_scenario("paper_fig9").controller.kind == "impedance_switch"
    assert load_scenario("paper_fig14").controller.kind == "hard_switch"
    assert load_scenario("panda_obstacle").human.kind == "virtual_hand"


def test_initial_task_space_start_is_solved_by_ik() -> None:
    scenario = load_scenario("paper_fig6")
    robot = build_robot(scenario)
    q0 = initial_configuration(scenario, robot)
    np.testing.assert_allclose(TaskKinematics(robot).position(q0), [0.19, 0.7], atol=1e-8)


def test_ik_out_of_reach_names_the_key() -> None:
    robot = build_robot(parse_scenario(MINIMAL))
    with pytest.raises(ConfigError, match=r"initial\.x0_m"):
        solve_ik(robot, [2.0, 0.0], robot.q0)


# -- schema errors name keys ----------------------------------------------------------------------
@pytest.mark.parametrize(
    "changes, key",
    [
        ({"bogus": 1}, "bogus"),
        ({"simulation.bogus_s": 1.0}, "simulation.bogus_s"),
        ({"simulation.duration_s": -1.0}, "simulation.duration_s"),
        ({"simulation.duration_s": "long"}, "simulation.duration_s"),
        ({"simulation.plant_dt_s": 3e-4}, "simulation.plant_dt_s"),
        ({"simulation.integrator": "euler"}, "simulation.integrator"),
        ({"noise.q_rad": -0.1}, "noise.q_rad"),
        ({"noise.seed": 1.5}, "noise.seed"),
        ({"robot.task": "xyz"}, "robot.task"),
        ({"robot.sea.defaults.stiffness": 3.0}, "robot.sea.defaults.stiffness"),
        ({"trajectory.radius_m": 0.0}, "trajectory.radius_m"),
        ({"trajectory.kind": "spiral"}, "trajectory.kind"),
        ({"trajectory.center_m": [0.2, 0.4, 0.1]}, "trajectory.center_m"),
        ({"controller.kind": "pid"}, "controller.kind"),
        ({"controller.gains.K_q": 20.0}, "controller.gains.K_q"),
        ({"controller.gains.alpha_q_per_s": -4.0}, "controller.gains.alpha_q_per_s"),
        ({"controller.intent.R_Nm": 1.0}, "controller.intent.R_Nm"),
        ({"controller.intent.kappa": 1.5}, "controller.intent.kappa"),
        ({"controller.hard_switch": {"proxy_force_limit_N": 1.0}}, "controller.hard_switch"),
        ({"controller.saturate": 1}, "controller.saturate"),
        ({"controller.config": {"saturate": False}}, "controller.config.saturate"),
        ({"human.kind": "ramp_hold", "human.t2_s": 3.0, "human.magnitude_N": [1.0, 0.0]}, "human.t1_s"),
        (
            {"human.kind": "ramp_hold", "human.t1_s": 3.0, "human.t2_s": 1.0, "human.magnitude_N": [1.0, 0.0]},
            "human.t2_s",
        ),
        (
            {"human.kind": "sinusoid", "human.amplitude_N": [1.0, 0.0, 2.0], "human.omega_rad_s": 1.0},
            "human.amplitude_N",
        ),
        ({"human.kind": "sinusoid", "human.amplitude_Nm": [1.0], "human.omega_rad_s": 1.0}, "human.amplitude_Nm"),
        ({"initial.q0_rad": [0.0, 1.0], "initial.x0_m": [0.2, 0.6]}, "initial.x0_m"),
        ({"report.path_tolerance_m": 0.0}, "report.path_tolerance_m"),
    ],
)
def test_errors_name_the_dotted_key(changes: dict, key: str) -> None:
    assert key in error_of(doc(**changes))


def test_errors_carry_the_dotted_key() -> None:
    with pytest.raises(ConfigError) as info:
        parse_scenario(doc(**{"simulation.duration_s": -1.0}))
    assert info.value.key == "simulation.duration_s"
    with pytest.raises(ConfigError) as info:
        parse_scenario(doc(**{"noise.q_rda": 0.1}))
    assert info.value.key == "noise.q_rda"
    assert "did you mean q_rad?" in str(info.value)


def test_a_misspelled_required_key_is_named_with_the_close_match() -> None:
    misspelled = doc()
    misspelled["simulation"] = {"duraton_s": 1.0}
    message = error_of(misspelled)
    assert "simulation.duration_s is required" in message
    assert "simulation.duraton_s" in message and "did you mean 'duration_s'?" in message
    # a known key that merely looks alike (t2_s for t1_s) is not called a misspelling
    message = error_of(doc(**{"human.kind": "ramp_hold", "human.t2_s": 3.0, "human.magnitude_N": [1.0, 0.0]}))
    assert "human.t1_s is required" in message and "did you mean" not in message


@pytest.mark.parametrize("key", ["alpha_q_per_s", "K_q_Nms_per_rad"])
def test_nan_gain_is_not_called_a_list(key: str) -> None:
    message = error_of(doc(**{f"controller.gains.{key}": float("nan")}))
    assert f"controller.gains.{key}" in message
    assert "must be a list" not in message


def test_obstacle_errors_name_the_indexed_key() -> None:
    base = doc(**{"robot.source": "panda"})
    base["trajectory"] = {"kind": "constant", "x_m": [0.4, 0.0, 0.4]}
    base["obstacles"] = [
        {"name": "a", "shape": "sphere", "radius_m": 0.05, "position_m": [0, 0, 0]},
        {"name": "b", "shape": "sphere", "radius_m": -0.05, "position_m": [0, 0, 0]},
    ]
    assert "obstacles[1].radius_m" in error_of(base)
    base["obstacles"][1] = {"name": "b", "shape": "box", "radius_m": 0.05, "position_m": [0, 0, 0]}
    assert "obstacles[1].radius_m" in error_of(base)
    base["obstacles"][1] = {"name": "b", "shape": "sphere", "radius_m": 0.05, "position_m": [0, 0]}
    assert "obstacles[1].position_m" in error_of(base)
    base["obstacles"][1] = {"name": "a", "shape": "sphere", "radius_m": 0.05, "position_m": [0, 0, 0]}
    assert "unique" in error_of(base)


def test_joint_task_uses_joint_units() -> None:
    one = {
        "robot": {"source": "one_joint"},
        "simulation": {"duration_s": 1.0},
        "trajectory": {"kind": "sinusoid", "offset_m": [0.0], "amplitude_rad": [0.28], "omega_rad_s": 3.14},
    }
    message = error_of(one)
    assert "trajectory.offset_m" in message and "trajectory.offset_rad" in message
    one["trajectory"]["offset_rad"] = one["trajectory"].pop("offset_m")
    scenario = parse_scenario(one)
    assert scenario.robot.task_kind == "joint"
    one["controller"] = {"kind": "hard_switch", "hard_switch": {"proxy_stiffness_N_per_m": 10.0}}
    assert "controller.hard_switch.proxy_stiffness_N_per_m" in error_of(one)
    one["controller"] = {"kind": "hard_switch", "hard_switch": {"proxy_stiffness_Nm_per_rad": 10.0}}
    assert parse_scenario(one).controller.hard.proxy_stiffness_N_per_m == 10.0


def test_controller_config_passthrough_is_validated() -> None:
    scenario = parse_scenario(doc(**{"controller.config": {"bogus_flag": True}}))
    with pytest.raises(ConfigError, match=r"controller\.config\.bogus_flag"):
        build(scenario)
    scenario = parse_scenario(doc(**{"controller.config": {"engagement": {"bogus_s": 1.0}}}))
    with pytest.raises(ConfigError, match=r"controller\.config\.engagement\.bogus_s"):
        build(scenario)
    scenario = parse_scenario(
        doc(**{"controller.config": {"engagement": {"omega_up_rad_s": 7.0}}, "initial.q0_rad": [0.5, 1.0]})
    )
    assert build(scenario).controller.config.engagement.omega_up_rad_s == 7.0


def test_virtual_hand_needs_an_obstacle_and_a_cartesian_task() -> None:
    hand = doc(**{"human.kind": "virtual_hand", "human.max_force_N": 30.0})
    assert "obstacles" in error_of(hand)
    hand["obstacles"] = [{"name": "ball", "shape": "sphere", "radius_m": 0.03, "position_m": [0.4, 0, 0.4]}]
    hand["human"]["max_force_N"] = -3.0
    assert "human.max_force_N" in error_of(hand)
    hand["human"]["max_force_N"] = 30.0
    hand["human"]["obstacle"] = "cube"
    assert "human.obstacle" in error_of(hand)


def test_bad_files() -> None:
    with pytest.raises(ConfigError, match="not found"):
        load_scenario("no_such_scenario")


def test_invalid_toml_names_the_file(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("[robot\nsource = 1\n")
    with pytest.raises(ConfigError, match="bad.toml"):
        load_scenario(bad)


def test_frozen_and_with_duration() -> None:
    scenario = load_scenario("paper_fig6")
    with pytest.raises(dataclasses.FrozenInstanceError):
        scenario.name = "x"  # type: ignore[misc]
    short = scenario.with_duration(0.5)
    assert short.simulation.duration_s == 0.5 and scenario.simulation.duration_s == 20.0
    assert isinstance(short, Scenario)


def test_initial_estimates_are_fractions_of_the_truth() -> None:
    scenario = parse_scenario(
        doc(**{"estimates.psi_q_fraction": 0.5, "estimates.psi_theta_fraction": 0.25, "initial.q0_rad": [0.5, 1.0]})
    )
    setup = build(scenario)
    np.testing.assert_allclose(setup.controller.psi_q0, 0.5 * true_parameters(setup.robot))
    np.testing.assert_allclose(setup.controller.psi_theta0, 0.25 * np.asarray(setup.robot.sea.D_theta))


def test_gain_errors_name_the_scenario_key() -> None:
    scenario = parse_scenario(
        doc(**{"controller.gains.K_q_Nms_per_rad": [20.0, 20.0, 20.0], "initial.q0_rad": [0.5, 1.0]})
    )
    with pytest.raises(ConfigError, match=r"controller\.gains\.K_q_Nms_per_rad"):
        build(scenario)


def test_robot_sources(tmp_path: Path) -> None:

    shutil.copy(shipped_robots_dir() / "two_link.urdf", tmp_path / "arm.urdf")
    (tmp_path / "s.toml").write_text(
        'robot = { source = "arm.urdf", task = "xz", task_frame = "end_effector" }\n'
        'trajectory = { kind = "constant", x_m = [0.3, 0.3] }\n'
        "simulation = { duration_s = 1.0 }\n"
        "initial = { x0_m = [0.3, 0.3], ik_seed_q_rad = [0.3, 1.0] }\n"
    )
    setup = build(load_scenario(tmp_path / "s.toml"))  # a URDF path, relative to the scenario file
    assert setup.robot.n == 2 and setup.robot.urdf_path == (tmp_path / "arm.urdf").resolve()
    ur3 = {
        "robot": {
            "source": "ur3",
            "sea": {
                "defaults": {
                    "stiffness_Nm_per_rad": 500.0,
                    "rotor_inertia_kgm2": 0.5,
                    "rotor_damping_Nms_per_rad": 2.0,
                    "link_damping_Nms_per_rad": 10.0,
                }
            },
        },
        "trajectory": {"kind": "constant", "x_m": [0.3, 0.1, 0.3]},
        "simulation": {"duration_s": 1.0},
        "controller": {
            "gains": {
                "alpha_q_per_s": 2.0,
                "K_q_Nms_per_rad": 5.0,
                "alpha_theta_per_s": 12.0,
                "K_theta_Nms_per_rad": 100.0,
                "K_e_Nm_per_rad": 2000.0,
            }
        },
    }
    setup = build(parse_scenario(ur3))  # an example-robot-data name with SEA parameters in the scenario
    assert setup.robot.n == 6 and float(setup.robot.sea.K[0]) == 500.0
    del ur3["robot"]["sea"]
    with pytest.raises(ConfigError, match=r"robot\.source"):
        build(parse_scenario(ur3))  # no SEA parameters: the message names the key and the cause


def test_hand_pushes_in_joint_units() -> None:
    scenario = load_scenario("paper_exp3")
    assert scenario.human.kind == "hand_pushes" and scenario.human.hand_max_force == 3.0
    assert [p.offset for p in scenario.human.hand_pushes] == [(0.5,), (-0.5,), (0.5,)]
    one = {
        "robot": {"source": "one_joint"},
        "simulation": {"duration_s": 1.0},
        "trajectory": {"kind": "sinusoid", "offset_rad": [0.0], "amplitude_rad": [0.28], "omega_rad_s": 3.14},
        "human": {
            "kind": "hand_pushes",
            "stiffness_N_per_m": 10.0,
            "max_force_Nm": 3.0,
            "pushes": [{"t1_s": 1.0, "t2_s": 2.0, "offset_rad": [0.5]}],
        },
    }
    assert "human.stiffness_N_per_m" in error_of(one)
    one["human"]["stiffness_Nm_per_rad"] = one["human"].pop("stiffness_N_per_m")
    one["human"]["pushes"][0]["offset_m"] = [0.5]
    assert "human.pushes[0].offset_m" in error_of(one)
    del one["human"]["pushes"][0]["offset_m"]
    assert parse_scenario(one).human.hand_stiffness == 10.0


def test_printed_kind_builds_the_printed_law() -> None:
    setup = build(load_scenario(SCENARIOS / "paper_fig6_printed.toml"))
    cfg = setup.controller.config
    printed = ControllerConfig.printed()
    for name in (
        "w_filter",
        "safe_reengagement",
        "theta_d_ddot",
        "e_p_sign",
        "robust_adaptation",
        "projection",
        "friction_columns",
        "freeze_when_saturated",
        "adaptation_metric",
        "pinv_damping",
        "pinv_singular_threshold",
        "null_space_gain_per_s",
    ):
        assert getattr(cfg, name) == getattr(printed, name), name
    assert cfg.gains.gamma_p == 0.0 and cfg.gains.K_q == 20.0  # the file's gains, without the normalised term
    assert cfg.D_q_lower_bound == (2.5, 2.5)  # as for the proposed kind: the robot's D_q


SEA_2000 = {"stiffness_Nm_per_rad": 2000.0, "rotor_inertia_kgm2": 0.5, "rotor_damping_Nms_per_rad": 2.0}


def test_intent_radius_in_the_unit_of_the_task() -> None:
    """force on a Cartesian task: R_N [N]; force on a joint task, tau_o, tau_ext: R_Nm [N·m]."""
    joint = {"robot.source": "one_joint", "trajectory": {"kind": "constant", "x_rad": [0.0]}}
    sc = parse_scenario(doc(**joint, **{"controller.intent": {"measure": "force", "R_Nm": 1.5}}))
    assert (sc.controller.intent, sc.controller.R, sc.controller.R_key) == ("force", 1.5, "R_Nm")
    with pytest.raises(ConfigError, match=r"'force' on a joint task has its radius in N·m: use controller.intent.R_Nm"):
        parse_scenario(doc(**joint, **{"controller.intent": {"measure": "force", "R_N": 1.5}}))
    with pytest.raises(ConfigError, match=r"controller.intent.R_Nm: the measure 'force' has its radius in N: use"):
        parse_scenario(doc(**{"controller.intent": {"measure": "force", "R_Nm": 1.5}}))
    sc = parse_scenario(doc(**{"controller.intent": {"measure": "tau_ext", "R_Nm": 2.0}}))
    assert (sc.controller.intent, sc.controller.R_key) == ("tau_ext", "R_Nm")
    with pytest.raises(ConfigError, match=r"'tau_ext' has its radius in N·m: use controller.intent.R_Nm"):
        parse_scenario(doc(**{"controller.intent": {"measure": "tau_ext", "R_N": 2.0}}))
    with pytest.raises(ConfigError, match=r"controller.intent.R_Nm"):
        parse_scenario(doc(**joint, **{"controller.intent": {"measure": "force", "R_Nm": -1.0}}))


def test_tau_ext_intent_builds_the_momentum_observer() -> None:
    sc = parse_scenario(
        doc(
            **{
                "controller.intent": {"measure": "tau_ext", "R_Nm": 2.0},
                "controller.config": {"momentum_observer_bandwidth_rad_s": 30.0},
                "initial.q0_rad": [0.5, 1.0],
            }
        )
    )
    ctl = build(sc).controller
    assert ctl.config.intent == "tau_ext" and ctl.momentum is not None and ctl.momentum.bandwidth == 30.0


def test_start_with_a_rank_deficient_task_is_an_error_naming_the_frame() -> None:
    """two_link stretched out (q = 0): the xz task Jacobian has rank 1."""
    with pytest.raises(ConfigError, match=r"initial configuration: the task Jacobian of frame 'end_effector' \(xz"):
        build(parse_scenario(doc(**{"initial.q0_rad": [0.0, 0.0]})))
    assert build(parse_scenario(doc(**{"initial.q0_rad": [0.5, 1.0]}))).q0.tolist() == [0.5, 1.0]


def test_robot_frame_keys(tmp_path: Path) -> None:
    """robot.task_offset_m and robot.locked_joints = {name = value} reach the loader."""
    base = {
        "robot": {"source": "panda", "task_offset_m": [0.0, 0.0, 0.05]},
        "trajectory": {"kind": "constant", "x_m": [0.3, 0.0, 0.5]},
        "simulation": {"duration_s": 1.0},
    }
    sc = parse_scenario(base)
    assert sc.robot.task_offset_m == (0.0, 0.0, 0.05)
    robot = build_robot(sc)
    assert robot.task.frame == "panda_hand_tcp_task_point"
    locked = {"panda_finger_joint1": 0.02, "panda_finger_joint2": 0.02}
    sc = parse_scenario({**base, "robot": {"source": "panda", "locked_joints": locked}})
    assert dict(sc.robot.locked_joints) == locked
    assert build_robot(sc).n == 7
    bad = {**base, "robot": {"source": "panda", "locked_joints": {"panda_finger_joint1": 0.5}}}
    with pytest.raises(ConfigError, match=r"robot.source = 'panda': .*locked joint 'panda_finger_joint1': value 0.5"):
        build_robot(parse_scenario(bad))
    with pytest.raises(ConfigError, match=r"robot.task_offset_m must be 3 numbers"):
        parse_scenario({**base, "robot": {"source": "panda", "task_offset_m": [0.1]}})
    with pytest.raises(ConfigError, match=r"robot.locked_joints: values must be numbers"):
        parse_scenario({**base, "robot": {"source": "panda", "locked_joints": {"panda_finger_joint1": "open"}}})
    dp = {"robot": {"source": "double_pendulum", "task": "yz", "sea": {"defaults": SEA_2000}}}
    with pytest.raises(
        ConfigError, match=r"robot.source = 'double_pendulum': .*frame 'link2' \(yz, 2 coordinates\) has rank 1"
    ):
        build_robot(parse_scenario({**base, **dp, "trajectory": {"kind": "constant", "x_m": [0.0, 0.2]}}))


def test_z1_task_frame_shared_by_a_link_and_a_fixed_joint_runs() -> None:
    """z1's gripperStator: `run` crashed with "Several frames match the filter" (exit 3) in the plant."""
    from sea_hri.sim.simulation import simulate

    sc = parse_scenario(
        {
            "robot": {
                "source": "z1",
                "task_frame": "gripperStator",
                "locked_joints": ["jointGripper"],
                "sea": {"defaults": {**SEA_2000, "stiffness_Nm_per_rad": 500.0, "link_damping_Nms_per_rad": 10.0}},
            },
            "trajectory": {"kind": "constant", "x_m": [0.3, 0.0, 0.3]},
            "initial": {"x0_m": [0.3, 0.0, 0.3], "ik_seed_q_rad": [0.0, 1.0, -1.0, 0.0, 0.0, 0.0]},
            "controller": {
                "gains": {
                    "alpha_q_per_s": 2.0,
                    "K_q_Nms_per_rad": 5.0,
                    "alpha_theta_per_s": 12.0,
                    "K_theta_Nms_per_rad": 100.0,
                    "K_e_Nm_per_rad": 2000.0,
                }
            },
            "simulation": {"duration_s": 0.05},
        }
    )
    setup = build(sc)
    log = simulate(setup.plant, setup.controller, setup.human, 0.05, measurement=setup.plant.reset(setup.q0))
    assert log.diverged_at_s is None
    np.testing.assert_allclose(log.x[0], [0.3, 0.0, 0.3], atol=1e-6)


def test_the_scenario_reference_is_up_to_date() -> None:
    """docs/scenario.md is generated from the schema (python -m sea_hri.scenario.reference > docs/scenario.md)."""
    from pathlib import Path

    from sea_hri.model.robot import SEA_KEYS
    from sea_hri.scenario.reference import scenario_reference

    text = scenario_reference()
    doc = Path(__file__).resolve().parents[1] / "docs" / "scenario.md"
    assert doc.read_text(encoding="utf-8") == text, (
        "regenerate: python -m sea_hri.scenario.reference > docs/scenario.md"
    )
    for key, (attribute, _) in SEA_KEYS.items():  # every SEA key in both spellings
        assert f"| `{key}` | `{attribute}` |" in text
    assert "allow_start_in_collision" in text and "### `[simulation]`" in text and "### `[[obstacles]]`" in text
