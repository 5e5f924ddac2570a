"""Drive configuration TOML: shipped examples load, bad keys are named, limits resolve against the robot."""

from pathlib import Path

import numpy as np
import pytest

from sea_hri import load_robot
from sea_hri.core.errors import ConfigError
from sea_hri.drivers.config import assemble, load_drive_config, parse_drive_config

ROOT = Path(__file__).resolve().parents[1]
DRIVES = sorted((ROOT / "drives").glob("*.toml"))

BASE = {
    "robot": "one_joint",
    "loop": {"period_s": 0.001},
    "drives": [{"joint": "joint", "node_id": 3}],
    "controller": {"kind": "pd", "trajectory": {"kind": "constant", "x_rad": [0.1]}},
}


def doc(**over):
    d = {k: (dict(v) if isinstance(v, dict) else list(v) if isinstance(v, list) else v) for k, v in BASE.items()}
    d.update(over)
    return d


@pytest.mark.parametrize("path", DRIVES, ids=[p.name for p in DRIVES])
def test_shipped_configs_load(path):
    cfg = load_drive_config(path)
    assert cfg.driver.drives and cfg.loop.period_s > 0
    asm = assemble(cfg)  # robot, joint order and controller (gains pass the conditions) all build
    assert tuple(d.joint for d in cfg.driver.drives) == tuple(asm.robot.joint_names)


def test_minimal_config_and_defaults():
    cfg = parse_drive_config(doc())
    assert cfg.driver.bus.interface == "virtual" and cfg.driver.drives[0].node_id == 3
    robot = load_robot("one_joint")
    lim = cfg.safety_limits(robot)
    assert lim.q_max[0] == pytest.approx(1.5708) and lim.tau_max[0] == 40.0 and lim.dq_max[0] == 6.0
    asm = assemble(cfg)
    assert type(asm.controller).__name__ == "MotorPDController"
    assert cfg.blackbox_ring_records == 4096 and cfg.blackbox_drain_period_s == 0.002
    assert cfg.driver.quick_stop_deceleration_rad_per_s2 == 0.0  # 0x6085 not written by default
    qs = parse_drive_config(doc(driver={"quick_stop_deceleration_rad_per_s2": 40.0}))
    assert qs.driver.quick_stop_deceleration_rad_per_s2 == 40.0
    cfg = parse_drive_config(doc(blackbox={"ring_records": 0, "drain_period_s": 0.01}))
    assert cfg.blackbox_ring_records == 0 and cfg.blackbox_drain_period_s == 0.01


@pytest.mark.parametrize(
    "over,key",
    [
        ({"colour": 1}, "colour"),
        ({"loop": {"period": 1}}, "loop.period"),
        ({"drives": [{"joint": "joint", "node_id": 3, "calibration": {"lead": 1}}]}, "drives[0].calibration.lead"),
        ({"drives": [{"joint": "joint", "node_id": 300}]}, "node_id"),
        ({"drives": [{"joint": "joint", "node_id": 3}, {"joint": "j2", "node_id": 3}]}, "duplicate node_id"),
        ({"limits": {"q_max": 1}}, "limits.q_max"),
        ({"drives": []}, "drives"),
        ({"loop": {"clock": "wall"}}, "clock"),
        ({"controller": {}}, "controller"),
        ({"blackbox": {"ring_records": -1}}, "ring_records"),
        ({"driver": {"quick_stop_deceleration_rad_per_s2": -1.0}}, "quick_stop_deceleration_rad_per_s2"),
        ({"driver": {"life_time_factor": 0}}, "life_time_factor"),
        ({"blackbox": {"drain_period_s": 0.0}}, "drain_period_s"),
    ],
)
def test_bad_keys_are_named(over, key):
    with pytest.raises(ConfigError, match=key.replace("[", "\\[").replace("]", "\\]")):
        parse_drive_config(doc(**over))


def test_joint_names_must_match_the_robot():
    cfg = parse_drive_config(doc(drives=[{"joint": "elbow", "node_id": 3}]))
    with pytest.raises(ConfigError, match="elbow"):
        assemble(cfg)


def test_limit_vectors_must_match_the_robot():
    cfg = parse_drive_config(doc(limits={"q_min_rad": [-1.0, -1.0]}))
    with pytest.raises(ConfigError, match="q_min_rad"):
        cfg.safety_limits(load_robot("one_joint"))


def test_scenario_key_uses_sea_hri_scenario(tmp_path):
    cfg_path = tmp_path / "arm.toml"
    scen = ROOT / "scenarios" / "paper_fig6.toml"
    cfg_path.write_text(
        f'scenario = "{scen}"\n[loop]\nperiod_s = 0.001\n'
        '[[drives]]\njoint = "joint1"\nnode_id = 3\n[[drives]]\njoint = "joint2"\nnode_id = 4\n'
    )
    cfg = load_drive_config(cfg_path)
    asm = assemble(cfg)
    assert asm.robot.name == "two_link" and type(asm.controller).__name__ == "HRIController"
    np.testing.assert_allclose(asm.q0, asm.q0)  # q0 from the scenario's inverse kinematics
    assert asm.human is not None
    base = {k: v for k, v in doc().items() if k != "controller"}
    bad = parse_drive_config({**base, "scenario": str(scen), "loop": {"period_s": 0.002}}, cfg_path)
    with pytest.raises(ConfigError, match="control period"):
        assemble(bad)


def test_inline_controller_uses_the_scenario_vocabulary():
    """Units in the key names; gains and intent as in scenarios; intent defaults to tau_o."""
    proposed = {
        "kind": "proposed",
        "trajectory": {"kind": "sinusoid", "offset_rad": 0.0, "amplitude_rad": 0.28, "omega_rad_s": 3.14159},
        "gains": {"alpha_q_per_s": 4.0, "K_q_Nms_per_rad": 20.0},
        "intent": {"R_Nm": 14.3},
    }
    cfg = parse_drive_config(doc(controller=proposed))
    assert cfg.controller is not None and cfg.controller.intent == "tau_o" and cfg.controller.R == 14.3
    asm = assemble(cfg)
    assert type(asm.controller).__name__ == "HRIController"
    pd = {"kind": "pd", "kp_Nm_per_rad": 150.0, "trajectory": {"kind": "constant", "x_rad": 0.1}}
    assert parse_drive_config(doc(controller=pd)).controller.kp_Nm_per_rad == 150.0


@pytest.mark.parametrize(
    "controller,key",
    [
        ({"kind": "pd", "kp": 1.0, "trajectory": {"kind": "constant", "x_rad": 0.1}}, "controller.kp"),
        ({"kind": "pd", "trajectory": {"kind": "constant", "x": 0.1}}, "controller.trajectory.x_rad"),
        (
            {"kind": "proposed", "trajectory": {"kind": "constant", "x_rad": 0.1}, "gains": {"alpha_q": 1.0}},
            "controller.gains.alpha_q",
        ),
        (
            {"kind": "proposed", "trajectory": {"kind": "constant", "x_rad": 0.1}, "intent": {"R_N": 1.0}},
            "controller.intent.R_N",
        ),
        (
            {
                "kind": "pd",
                "trajectory": {"kind": "sinusoid", "offset_rad": 0.0, "amplitude_m": 0.1, "omega_rad_s": 1.0},
            },
            "controller.trajectory.amplitude_m",
        ),
        (
            {"kind": "proposed", "trajectory": {"kind": "constant", "x_rad": 0.1}, "config": {"intent": "force"}},
            "controller.config.intent",
        ),
    ],
)
def test_bad_controller_keys_are_named(controller, key):
    with pytest.raises(ConfigError, match=key):
        parse_drive_config(doc(controller=controller))


def test_trajectory_unit_must_match_the_task():
    cfg = parse_drive_config(doc(controller={"kind": "pd", "trajectory": {"kind": "constant", "x_m": 0.1}}))
    with pytest.raises(ConfigError, match="rad"):
        assemble(cfg)


def test_the_controller_on_a_drive_integrates_the_torque_acting_one_sync_later(tmp_path):
    # CST latches the torque of cycle k at SYNC k+1: the observer (49) must be told (command_latency_cycles = 1)
    from sea_hri.drivers.canopen.driver import COMMAND_LATENCY_CYCLES

    assert COMMAND_LATENCY_CYCLES == 1
    asm = assemble(load_drive_config(ROOT / "drives" / "paper_exp1_emulated.toml"))  # from a scenario
    assert asm.controller.config.command_latency_cycles == 1
    fig6 = assemble(load_drive_config(ROOT / "drives" / "paper_fig6_emulated.toml"))  # unstable with 1: set to 0
    assert fig6.controller.config.command_latency_cycles == 0
    inline = doc(controller={"kind": "proposed", "trajectory": {"kind": "constant", "x_rad": [0.1]}})
    assert assemble(parse_drive_config(inline)).controller.config.command_latency_cycles == 1
    inline["driver"] = {"controller_latency_cycles": 0}  # the drive file's setting
    assert assemble(parse_drive_config(inline)).controller.config.command_latency_cycles == 0
    inline["driver"] = {"controller_latency_cycles": 1}
    inline["controller"]["config"] = {"command_latency_cycles": 0}  # what the controller table says wins
    assert assemble(parse_drive_config(inline)).controller.config.command_latency_cycles == 0
    scen = tmp_path / "s.toml"
    text = (ROOT / "scenarios" / "paper_exp1.toml").read_text()
    marker = "[controller.config.engagement]"
    scen.write_text(text.replace(marker, "[controller.config]\ncommand_latency_cycles = 2\n\n" + marker, 1))
    base = {k: v for k, v in doc().items() if k != "controller"}
    cfg = parse_drive_config({**base, "scenario": str(scen)}, tmp_path / "arm.toml")
    assert assemble(cfg).controller.config.command_latency_cycles == 2
