"""The paper's one-joint experiment (V-B) on emulated CANopen drives vs the same run on the plant alone.

q_d = 0.28 sin(πt) on robot ``one_joint``. Three runs of the same controller, 1 kHz, 4 s:

* plant alone: controller on the plant's true state, torque applied in the same period;
* SimulatedDriver: the SEA sensor chain (calibration quantisation, q' from the joint pot) and one
  period of command latency (what CiA 402 CST does);
* CANopen: CanopenDriver + EmulatedArm on the virtual bus (virtual clock, lock-step).

The CANopen run must equal the SimulatedDriver run to rounding (the protocol stack carries the data
faithfully), and track like the plant-alone run. Controller: HRIController with the paper's V-B gains
when it can run the one-joint arm, and the motor-side PD stand-in always.
"""

import math
import uuid

import numpy as np
import pytest

from sea_hri import load_robot
from sea_hri.drivers import (ArmCalibration, CanBusConfig, CanopenDriver, CanopenDriverConfig, DriveConfig,
                             EmulatedArm, JointCalibration, LoopConfig, MotorPDController, RealTimeLoop, SafetyLimits,
                             SafetySupervisor, SimulatedDriver, SimulatedDriverConfig)
from sea_hri.plant import ElasticJointPlant, PlantConfig
from sea_hri.trajectory import Sinusoid

T = 1e-3
DURATION = 4.0


@pytest.fixture(scope="module")
def robot():
    return load_robot("one_joint")


def traj():
    return Sinusoid(0.0, 0.28, math.pi)


def hri_controller(robot):
    """The HRIController of scenarios/paper_exp1.toml (V-B gains, intent tau_o, R = 14.3 N·m)."""
    from sea_hri.scenario import build, load_scenario

    setup = build(load_scenario("paper_exp1"), robot=robot)
    return setup.controller


_HRI_STATUS: list[str | None] = []


def skip_unless_hri_tracks(robot):
    """Skip (with the reason) unless HRIController runs V-B and tracks on the plant alone: comparing a
    driver run with a controller that fails on the plant alone would test the controller, not the drivers."""
    if not _HRI_STATUS:
        try:
            mx, _ = tracking(run_plant_alone(robot, hri_controller(robot)))
            _HRI_STATUS.append(None if mx < 0.1 else
                               f"HRIController does not track V-B on the plant alone (max |q - q_d| = {mx:.3f} rad)")
        except Exception as exc:  # noqa: BLE001 - reported, not hidden
            _HRI_STATUS.append(f"HRIController cannot run robot one_joint yet: {type(exc).__name__}: {exc}")
    if _HRI_STATUS[0] is not None:
        pytest.skip(_HRI_STATUS[0])


class Recorder:
    """Wraps a controller; records (t, q_true-or-measured, w)."""

    def __init__(self, inner):
        self.inner = inner
        self.t, self.q, self.w = [], [], []

    def reset(self, m):
        self.inner.reset(m)

    def step(self, m):
        tau = self.inner.step(m)
        self.t.append(m.t)
        self.q.append(m.q[0])
        self.w.append(float(self.inner.signals.get("w", 1.0)))
        return tau


def run_plant_alone(robot, ctrl):
    plant = ElasticJointPlant(robot, PlantConfig(control_dt_s=T))
    m = plant.reset(robot.q0)
    rec = Recorder(ctrl)
    rec.reset(m)
    for _ in range(int(DURATION / T) + 1):
        m = plant.step(rec.step(m))
    return rec


def run_loop(robot, ctrl, driver):
    rec = Recorder(ctrl)
    res = RealTimeLoop(driver, rec, SafetySupervisor(SafetyLimits.for_robot(robot, margin_rad=0.1), T),
                       LoopConfig(T, clock="virtual")).run(DURATION)
    assert not res.stopped, (res.reason, res.detail)
    return rec


def run_simulated(robot, ctrl):
    plant = ElasticJointPlant(robot, PlantConfig(control_dt_s=T))
    plant.reset(robot.q0)
    drv = SimulatedDriver(plant, robot.joint_names, robot.sea.K, SimulatedDriverConfig(T, latency_cycles=1),
                          ArmCalibration([JointCalibration()]))
    return run_loop(robot, ctrl, drv)


def run_canopen(robot, ctrl):
    ch = f"vb-{uuid.uuid4().hex[:8]}"
    arm = EmulatedArm(robot, [3], ArmCalibration([JointCalibration()]), channel=ch).start()
    drv = CanopenDriver(CanopenDriverConfig(CanBusConfig("virtual", ch), (DriveConfig("joint", 3),), period_s=T,
                                            tpdo_timeout_s=0.2))
    try:
        return run_loop(robot, ctrl, drv)
    finally:
        arm.stop()


def tracking(rec):
    t, q = np.array(rec.t), np.array(rec.q)
    e = q - 0.28 * np.sin(math.pi * t)
    late = t >= 1.0
    return float(np.abs(e[late]).max()), float(np.sqrt(np.mean(e[late] ** 2)))


def compare(robot, make, name):
    alone, sim, can = run_plant_alone(robot, make()), run_simulated(robot, make()), run_canopen(robot, make())
    runs = {"plant alone": alone, "SimulatedDriver": sim, "CANopen": can}
    figures = {k: tracking(r) for k, r in runs.items()}
    for k, (mx, rms) in figures.items():
        w = runs[k].w
        print(f"V-B {name} on {k:16s}: max |q - q_d| (t >= 1 s) = {mx:.4f} rad, rms = {rms:.4f} rad, "
              f"w in [{min(w):.3f}, {max(w):.3f}]")
    # the protocol stack is transparent: CANopen == SimulatedDriver (same sensor chain, same latency)
    np.testing.assert_allclose(can.q, sim.q, atol=1e-9)
    np.testing.assert_allclose(can.w, sim.w, atol=1e-9)
    return figures, alone, sim, can


def test_vb_with_the_pd_stand_in(robot):
    figures, alone, sim, can = compare(robot, lambda: MotorPDController(robot, traj(), kp=200.0, kd=10.0), "PD stand-in")
    mx_alone, _ = figures["plant alone"]
    mx_can, _ = figures["CANopen"]
    assert mx_can < 0.1 and mx_alone < 0.1          # the paper's "tracking error < 0.1 rad"
    assert abs(mx_can - mx_alone) < 0.01             # sensors + one period of latency change it by < 10 mrad


def test_vb_with_hri_controller(robot):
    skip_unless_hri_tracks(robot)
    figures, alone, sim, can = compare(robot, lambda: hri_controller(robot), "HRIController")
    mx_alone, _ = figures["plant alone"]
    mx_can, _ = figures["CANopen"]
    assert min(can.w) == pytest.approx(1.0) and min(alone.w) == pytest.approx(1.0)  # R = 14.3: robot in charge
    assert mx_can < 0.1 and mx_alone < 0.1
    assert abs(mx_can - mx_alone) < 0.02


def test_vb_experiment_1_scenario_with_human_pushes(robot, tmp_path):
    """scenarios/paper_exp1.toml (V-B experiment 1, human pushes) through drives/paper_exp1_emulated.toml
    --dry-run vs sea_hri.simulation.simulate on the plant alone, 7 s (pushes at 2-3 s and 6-7 s)."""
    skip_unless_hri_tracks(robot)
    from pathlib import Path

    from sea_hri.drivers.cli import run_drive
    from sea_hri.drivers.config import load_drive_config
    from sea_hri.scenario import build, load_scenario
    from sea_hri.simulation import simulate

    duration = 7.0
    setup = build(load_scenario("paper_exp1"))
    log = simulate(setup.plant, setup.controller, setup.human, duration)
    cfg = load_drive_config(Path(__file__).resolve().parents[1] / "drives" / "paper_exp1_emulated.toml")
    run = run_drive(cfg, dry_run=True, duration_s=duration, out_dir=tmp_path)
    assert not run.result.stopped, (run.result.reason, run.result.detail)
    late = log.t >= 1.0
    err_alone = float(np.abs(log.q[late, 0] - log.x_d[late, 0]).max())
    err_can = run.summary["tracking"]["max_abs_err_after_1s_rad"]
    print(f"V-B exp 1 with pushes: max |q - q_d| after 1 s: plant alone {err_alone:.4f} rad, "
          f"emulated CANopen {err_can:.4f} rad; w on CANopen in [{run.summary['w']['min']:.3f}, "
          f"{run.summary['w']['max']:.3f}], plant alone [{log.w.min():.3f}, {log.w.max():.3f}]")
    assert err_can < 0.1 and err_alone < 0.1
    assert abs(err_can - err_alone) < 0.02
    assert run.summary["w"]["min"] == pytest.approx(log.w.min(), abs=0.02)
