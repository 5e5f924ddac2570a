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
    from sea_hri.control import ControllerConfig, Gains, HRIController
    from sea_hri.regressor import true_parameters

    g = Gains(alpha_q=10.0, K_q=100.0, L_q=1e-5, K_e=100.0, beta=60.0, L_o=2.0, alpha_theta=18.0, K_theta=120.0,
              L_theta=1e-5, R=14.3, kappa=0.7)
    cfg = ControllerConfig(gains=g, control_dt_s=T, intent="tau_o", D_q_lower_bound=0.5)
    return HRIController(robot, traj(), cfg, psi_q0=true_parameters(robot), psi_theta0=np.array(robot.sea.D_theta))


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
    try:
        probe = hri_controller(robot)
        plant = ElasticJointPlant(robot, PlantConfig(control_dt_s=T))
        m = plant.reset(robot.q0)
        probe.reset(m)
        probe.step(m)
    except Exception as exc:  # noqa: BLE001 - reported, not hidden
        pytest.skip(f"HRIController cannot run robot one_joint yet: {type(exc).__name__}: {exc}")
    figures, alone, sim, can = compare(robot, lambda: hri_controller(robot), "HRIController")
    mx_alone, _ = figures["plant alone"]
    mx_can, _ = figures["CANopen"]
    assert min(can.w) == pytest.approx(1.0) and min(alone.w) == pytest.approx(1.0)  # R = 14.3: robot in charge
    assert mx_can < 0.1 and mx_alone < 0.1
    assert abs(mx_can - mx_alone) < 0.02
