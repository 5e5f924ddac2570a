"""Cost of the live meshcat view during a closed-loop run (1 kHz control), per simulated second.

Runs simulate() on the same plant/controller with: no callback, a no-op callback, and
LiveView at 30 Hz and 60 Hz (wall-clock throttled); prints wall time per simulated second and
the overhead of each against the no-op callback, measured in the same run (min of R repeats).
Usage: python bench_viz.py [two_link|panda ...] [--duration 3] [--repeats 2]
"""
import argparse, time
import numpy as np
from sea_hri import load_robot
from sea_hri.sim.plant import ElasticJointPlant, PlantConfig
from sea_hri.interaction.human import SinusoidForce
from sea_hri.sim.simulation import simulate
from sea_hri.model.kinematics import TaskKinematics
from sea_hri.viz import LiveView, open_viewer


class MotorPD:
    """Motor-side PD holding theta at the static equilibrium of q0 (a cheap stand-in controller)."""
    def __init__(self, robot):
        self.robot, self.kin = robot, TaskKinematics(robot)
        self.theta_d = robot.static_equilibrium_theta(robot.q0)
        self.x_d = self.kin.position(robot.q0)
        self.Kp, self.Kd = 20.0 * np.asarray(robot.sea.K), 2.0 * np.sqrt(np.asarray(robot.sea.B) * 20 * np.asarray(robot.sea.K))
        self.signals = {"w": 1.0, "x": self.x_d.copy(), "x_d": self.x_d}
    def reset(self, m): pass
    def step(self, m):
        self.kin.update(m.q, m.dq)
        self.signals["x"] = self.kin.x
        self.signals["w"] = 1.0 if m.f_e is None or np.linalg.norm(m.f_e) < 2 else 0.0
        return self.robot.gravity(m.q) + self.Kp / 20 * (self.theta_d - m.theta) - self.Kd * m.dtheta


def controller_for(robot):
    if robot.name == "two_link":
        try:
            from sea_hri.control.controller import HRIController
            from sea_hri.control.trajectory import Circle
            return HRIController(robot, Circle([0.2, 0.4], 0.2, 0.5)), "HRIController (paper V-A gains)"
        except Exception as exc:  # controller still in progress
            print("HRIController unavailable:", type(exc).__name__, exc)
    return MotorPD(robot), "motor PD stand-in"


def cpu_s(pid):
    """utime + stime [s] of a process, from /proc/PID/stat."""
    import os
    fields = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def run(robot, ctrl, duration, callback):
    plant = ElasticJointPlant(robot, PlantConfig())
    meas = plant.reset(robot.q0)
    human = SinusoidForce(np.full(robot.m, 5.0), 1.0)
    t0, c0 = time.perf_counter(), time.process_time()
    log = simulate(plant, ctrl, human, duration, callback=callback, measurement=meas)
    assert not log.diverged, log.diverged_at_s
    return time.perf_counter() - t0, time.process_time() - c0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("robots", nargs="*", default=["two_link", "panda"])
    ap.add_argument("--duration", type=float, default=3.0)
    ap.add_argument("--repeats", type=int, default=2)
    a = ap.parse_args()
    for name in a.robots:
        robot = load_robot(name)
        ctrl, label = controller_for(robot)
        viewer = open_viewer(robot, port=0)
        try:
            res = {}
            for key, make in [("none", lambda: None), ("noop", lambda: (lambda *args: None)),
                              ("live30", lambda: LiveView(viewer, 30.0)), ("live60", lambda: LiveView(viewer, 60.0))]:
                best, frames, busy, server, cpu = np.inf, 0, 0.0, 0.0, np.inf
                for _ in range(a.repeats):
                    cb = make()
                    c0 = cpu_s(viewer.server.process.pid)
                    wall, proc = run(robot, ctrl, a.duration, cb)
                    cpu = min(cpu, proc)
                    if cb is not None and hasattr(cb, "flush"):
                        viewer.flush()
                    c1 = cpu_s(viewer.server.process.pid)
                    if wall < best:
                        best = wall
                        frames = getattr(cb, "frames", 0); busy = getattr(cb, "busy_s", 0.0); server = c1 - c0
                res[key] = (best / a.duration, frames, busy, server, cpu / a.duration)
            print(f"\n{name} ({robot.n} joints, {label}), 1 kHz control, {a.duration} s simulated, min of {a.repeats}:")
            base, base_cpu = res["noop"][0], res["noop"][4]
            for key, (wps, frames, busy, server, cps) in res.items():
                extra = (f"\n          {frames} frames, {1e3 * busy / max(frames, 1):.2f} ms/frame in the callback = "
                         f"{busy / a.duration * 1e3:.1f} ms per sim s; server process CPU {server / a.duration * 1e3:.0f} ms per sim s"
                         if frames else "")
                print(f"  {key:7s} wall {wps * 1e3:7.1f} ms per sim s ({1e3 * (wps - base):+6.1f} vs no-op);"
                      f" CPU of the sim process {cps * 1e3:7.1f} ms per sim s ({1e3 * (cps - base_cpu):+6.1f} vs no-op){extra}")
        finally:
            viewer.close()


if __name__ == "__main__":
    main()
