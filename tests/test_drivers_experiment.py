"""The paper's one-joint experiments (V-B) on emulated CANopen drives vs the same runs on the plant alone.

q_d = 0.28 sin(πt) on the one-joint arm, 1 kHz. Runs of the same controller:

* plant alone: controller on the plant's true state, torque applied in the same period;
* SimulatedDriver: the SEA sensor chain (calibration quantisation, q' from the joint pot) and one
  period of command latency (what CiA 402 CST does);
* CANopen: CanopenDriver + EmulatedArm on the virtual bus (virtual clock, lock-step).

The CANopen run must equal the SimulatedDriver run to rounding (the protocol stack carries the data
faithfully) and track like the plant-alone run. Controllers: the motor-side PD stand-in, and the
HRIController of scenarios/paper_exp1.toml (skipped, with the reason, if it cannot track V-B on the
plant alone: a driver comparison would then test the controller). The scenario runs
(paper_exp1 / paper_exp3, with the human push) go through ``sea-hri drive --dry-run``'s code path.
"""

import math
import uuid
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from sea_hri import load_robot
from sea_hri.app.drive import run_drive
from sea_hri.control.trajectory import Sinusoid
from sea_hri.drivers import (
    ArmCalibration,
    CanBusConfig,
    CanopenDriver,
    CanopenDriverConfig,
    DriveConfig,
    EmulatedArm,
    JointCalibration,
    LoopConfig,
    MotorPDController,
    RealTimeLoop,
    SafetyLimits,
    SafetySupervisor,
    SimulatedDriver,
    SimulatedDriverConfig,
    read_blackbox,
)
from sea_hri.drivers.config import load_drive_config, scenario_on_a_drive
from sea_hri.model.kinematics import TaskKinematics
from sea_hri.scenario import build, build_robot, load_scenario
from sea_hri.sim.plant import ElasticJointPlant, PlantConfig
from sea_hri.sim.simulation import simulate

T = 1e-3
DURATION = 3.0


@pytest.fixture(scope="module")
def robot():
    return load_robot("one_joint")


@pytest.fixture(scope="module")
def vb_robot():
    """The arm of scenarios/paper_exp1.toml (one_joint with the scenario's SEA overrides, e.g. B)."""

    return build_robot(load_scenario("paper_exp1"))


def traj():
    return Sinusoid(0.0, 0.28, math.pi)


def hri_controller(robot):
    """The HRIController of scenarios/paper_exp1.toml (V-B gains but K_q, intent tau_o, R = 14.3 N·m)."""

    setup = build(load_scenario("paper_exp1"), robot=robot)
    return setup.controller


_HRI_STATUS: list[str | None] = []


def require_hri_tracks(robot):
    """Fail early, with the reason, unless HRIController runs V-B and tracks on the plant alone:
    comparing a driver run with a controller that fails on the plant alone would test the
    controller, not the drivers."""
    if not _HRI_STATUS:
        mx, _ = tracking(run_plant_alone(robot, hri_controller(robot)))
        _HRI_STATUS.append(
            None if mx < 0.1 else f"HRIController does not track V-B on the plant alone (max |q - q_d| = {mx:.3f} rad)"
        )
    assert _HRI_STATUS[0] is None, _HRI_STATUS[0]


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


def run_loop(robot, ctrl, driver, dtau_max=5000.0):
    rec = Recorder(ctrl)
    sup = SafetySupervisor(SafetyLimits.for_robot(robot, margin_rad=0.1, dtau_max=dtau_max), T)
    res = RealTimeLoop(driver, rec, sup, LoopConfig(T, clock="virtual")).run(DURATION)
    assert not res.stopped, (res.reason, res.detail)
    rec.saturated = sup.state.saturated
    return rec


def run_simulated(robot, ctrl, dtau_max=5000.0):
    plant = ElasticJointPlant(robot, PlantConfig(control_dt_s=T))
    plant.reset(robot.q0)
    drv = SimulatedDriver(
        plant,
        robot.joint_names,
        robot.sea.K,
        SimulatedDriverConfig(T, latency_cycles=1),
        ArmCalibration([JointCalibration()]),
    )
    return run_loop(robot, ctrl, drv, dtau_max)


def run_canopen(robot, ctrl, dtau_max=5000.0):
    ch = f"vb-{uuid.uuid4().hex[:8]}"
    arm = EmulatedArm(robot, [3], ArmCalibration([JointCalibration()]), channel=ch).start()
    drv = CanopenDriver(
        CanopenDriverConfig(
            CanBusConfig("virtual", ch), (DriveConfig("joint", 3),), period_s=T, heartbeat_timeout_s=1.0
        ),
        lockstep=arm.lockstep_barrier,  # waits for each SYNC's TPDOs: the same result under any load
    )
    try:
        return run_loop(robot, ctrl, drv, dtau_max)
    finally:
        arm.stop()


def tracking(rec):
    t, q = np.array(rec.t), np.array(rec.q)
    e = q - 0.28 * np.sin(math.pi * t)
    late = t >= 1.0
    return float(np.abs(e[late]).max()), float(np.sqrt(np.mean(e[late] ** 2)))


def compare(robot, make, name, dtau_max=5000.0):
    alone = run_plant_alone(robot, make())
    sim, can = run_simulated(robot, make(), dtau_max), run_canopen(robot, make(), dtau_max)
    runs = {"plant alone": alone, "SimulatedDriver": sim, "CANopen": can}
    figures = {k: tracking(r) for k, r in runs.items()}
    for k, (mx, rms) in figures.items():
        w = runs[k].w
        sat = getattr(runs[k], "saturated", 0)
        print(
            f"V-B {name} on {k:16s}: max |q - q_d| (t >= 1 s) = {mx:.4f} rad, rms = {rms:.4f} rad, "
            f"w in [{min(w):.3f}, {max(w):.3f}]" + (f", {sat} cycles rate/torque-limited" if k != "plant alone" else "")
        )
    # the protocol stack is transparent: CANopen == SimulatedDriver (same sensor chain, same latency)
    np.testing.assert_allclose(can.q, sim.q, atol=1e-9)
    np.testing.assert_allclose(can.w, sim.w, atol=1e-9)
    return figures, alone, sim, can


def test_vb_with_the_pd_stand_in(robot):
    figures, alone, sim, can = compare(
        robot, lambda: MotorPDController(robot, traj(), kp=200.0, kd=10.0), "PD stand-in"
    )
    mx_alone, _ = figures["plant alone"]
    mx_can, _ = figures["CANopen"]
    assert mx_can < 0.1 and mx_alone < 0.1  # the paper's "tracking error < 0.1 rad"
    assert abs(mx_can - mx_alone) < 0.01  # sensors + one period of latency change it by < 10 mrad


def test_vb_with_hri_controller(vb_robot):
    """With the torque-rate limit out of the way (1e6 N·m/s) the drivers' sensor chain and the period of
    CST latency leave the tracking of the plant-alone run unchanged to a few mrad."""
    robot = vb_robot
    require_hri_tracks(robot)
    figures, alone, sim, can = compare(
        robot, lambda: hri_controller(robot), "HRIController, no rate limit", dtau_max=1e6
    )
    mx_alone, _ = figures["plant alone"]
    mx_can, _ = figures["CANopen"]
    assert min(can.w) == pytest.approx(1.0) and min(alone.w) == pytest.approx(1.0)  # R = 14.3: robot in charge
    assert mx_can < 0.1 and mx_alone < 0.1  # the paper's "tracking error < 0.1 rad"
    assert abs(mx_can - mx_alone) < 0.005


def test_vb_with_hri_controller_and_the_default_rate_limit(vb_robot):
    """The supervisor's default 5000 N·m/s rate limit clips the controller's torque steps (it moves by tens of
    N·m per period): with one period of latency the error grows, but stays under the paper's 0.1 rad."""
    robot = vb_robot
    require_hri_tracks(robot)
    sim = run_simulated(robot, hri_controller(robot))
    can = run_canopen(robot, hri_controller(robot))
    mx, rms = tracking(can)
    print(
        f"V-B HRIController on CANopen, dtau_max 5000 N·m/s: max |q - q_d| (t >= 1 s) = {mx:.4f} rad, "
        f"rms {rms:.4f} rad, {can.saturated} of {len(can.t)} cycles rate/torque-limited"
    )
    np.testing.assert_allclose(can.q, sim.q, atol=1e-9)
    assert mx < 0.1 and can.saturated == 0


def run_scenario_on_simulated_driver(name, duration, latency, calibrated):
    """A shipped scenario on SimulatedDriver (its human applied to the plant), supervisor rate limit off; with
    ``latency`` 1 the controller is told it as on a drive (:func:`scenario_on_a_drive`)."""

    sc = load_scenario(name)
    st = build(scenario_on_a_drive(sc) if latency else sc)
    r = st.robot
    kin = TaskKinematics(r)

    def human(p):
        kin.update(p.q, p.dq)
        return st.human.force(p.t, kin.x, kin.J @ p.dq)

    plant = ElasticJointPlant(r, PlantConfig(control_dt_s=T))
    plant.reset(st.q0)
    cfg = SimulatedDriverConfig(T, latency_cycles=latency, dq_source="difference" if calibrated else "plant")
    drv = SimulatedDriver(
        plant,
        r.joint_names,
        r.sea.K,
        cfg,
        ArmCalibration([JointCalibration()]) if calibrated else None,
        external_force=human,
    )
    rec = Recorder(st.controller)
    sup = SafetySupervisor(
        SafetyLimits(np.array([-1.4]), np.array([1.4]), np.array([6.0]), np.asarray(r.sea.tau_max), np.array([1e6])), T
    )
    res = RealTimeLoop(drv, rec, sup, LoopConfig(T, clock="virtual")).run(duration)
    return res, np.array(rec.t), np.array(rec.q), np.array(rec.w)


@pytest.mark.parametrize("exp", [1, 3])
def test_vb_experiment_scenario_with_human_pushes(vb_robot, tmp_path, exp):
    """scenarios/paper_exp{1,3}.toml (V-B experiments 1 and 3: R = 14.3 and 1.17 N·m, a human push at 2-3 s)
    through drives/paper_exp{1,3}_emulated.toml --dry-run, vs the plant alone (sea_hri.sim.simulation.simulate).

    Always: the dry run equals the SimulatedDriver run with the same sensor chain and latency, and with zero
    latency and ideal sensors the SimulatedDriver run equals the plant-alone run (the scenario's human, initial
    state and controller are wired alike). Experiment 1 (always robot-in-charge) then tracks like the plant
    alone, and so does experiment 3 (switching): robot in charge 79.9 % on the drives vs 83.1 % alone, the
    controller told the one period of CST latency (with the printed observer gain beta = 60 that latency made it
    chatter: 69.5 % vs 86.9 %). Both hand over at 2.138 s; the robot takes over again 0.11 s later on the drives
    (2.841 vs 2.729 s): with the ``tau_o`` intent (65) the robot's own pull towards the captured reference reads
    as intent, and the capture's slow start (``omega_capture_push_rad_s``) makes it pull longer (85.6 % vs
    85.8 % with the capture at ``omega_c`` from its start, whose largest per-step torque over
    ``sea-hri run scenarios/paper_exp3.toml`` is 19.6 N·m, at the first push, against 6.4 with the slow start)."""
    require_hri_tracks(vb_robot)

    duration = 3.5
    setup = build(load_scenario(f"paper_exp{exp}"))
    log = simulate(setup.plant, setup.controller, setup.human, duration)
    cfg = load_drive_config(Path(__file__).resolve().parents[1] / "drives" / f"paper_exp{exp}_emulated.toml")
    cfg = replace(cfg, limits=replace(cfg.limits, dtau_max_Nm_per_s=(1e6,)))  # rate limit off (see above)
    run = run_drive(cfg, dry_run=True, duration_s=duration, out_dir=tmp_path)
    assert not run.result.stopped, (run.result.reason, run.result.detail)
    bb = read_blackbox(run.blackbox_path)
    _, _, q_sim, w_sim = run_scenario_on_simulated_driver(f"paper_exp{exp}", duration, 1, True)
    np.testing.assert_allclose(bb["q"][:, 0], q_sim, atol=1e-9)  # CANopen == SimulatedDriver
    np.testing.assert_allclose(bb["w"][:, 0], w_sim, atol=1e-9)
    _, t0, q0, w0 = run_scenario_on_simulated_driver(f"paper_exp{exp}", duration, 0, False)
    n = min(len(q0), len(log.q))
    np.testing.assert_allclose(t0[:n], log.t[:n], atol=1e-12)
    np.testing.assert_allclose(q0[:n], log.q[:n, 0], atol=1e-6)  # ideal driver == plant alone
    late = log.t >= 1.0
    err_alone = float(np.abs(log.q[late, 0] - log.x_d[late, 0]).max())
    err_can = run.summary["tracking"]["max_abs_err_after_1s_rad"]
    in_charge_alone = float(np.mean(log.w > 0.5))
    in_charge_can = run.summary["w"]["fraction_robot_in_charge"]
    print(
        f"V-B exp {exp} with a push: max |q - q_d| after 1 s: plant alone {err_alone:.4f} rad, emulated CANopen "
        f"{err_can:.4f} rad; w in [{run.summary['w']['min']:.3f}, {run.summary['w']['max']:.3f}] vs "
        f"[{log.w.min():.3f}, {log.w.max():.3f}]; robot in charge (w > 0.5) {100 * in_charge_can:.1f} % vs "
        f"{100 * in_charge_alone:.1f} % of the time"
    )
    assert abs(err_can - err_alone) < 0.01  # the push moves the arm alike on both
    assert in_charge_can == pytest.approx(in_charge_alone, abs=0.05)  # and the modes switch alike (3.2 % apart)
