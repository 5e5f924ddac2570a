"""Benchmark of the elastic-joint plant (sea_hri.sim.plant) against raw Pinocchio calls and MuJoCo.

Run: ``/work/venv/bin/python benchmarks/bench_plant.py [--robots two_link ur5 panda]`` (about
2-3 min for the three). Robots two_link, ur5, panda, with the benchmark SEA parameters on every
joint: K = 2000 N·m/rad, B = 0.5 kg·m², D_θ = 2 N·m·s/rad, D_q = 1 N·m·s/rad.

(a) Cost of one plant step beside the raw Pinocchio calls it makes, timed in the same run:
    an RK4 substep makes 4 ``aba`` calls (+ 4 ``computeFrameJacobian`` with a force); the
    substep cost is ``t(step of 100 substeps) / 100`` (public API only; an upper bound).
(b) A 3 s open-loop run at 1 kHz control (τ, f_e held per period): τ = g(q0) + 5 sin(2π t + i)
    N·m, f_e = 5 sin(π t + j) N; wall time per simulated second, and the largest link-angle
    error over the run against a converged reference (our RK4 at dt = 1e-3/64 s; its own
    error is estimated against dt = 1e-3/32).
(c) MuJoCo's RK4 on the same robot (benchmarks/mujoco_sea.py: rotors + spring tendons, built
    from the Pinocchio model): first its converged run against our reference (validates both
    models), then, for each of our rows, the largest MuJoCo timestep 1e-3/k reaching the same
    error or better, its time, and the ratio ours / MuJoCo. MuJoCo's loop only sets ``ctrl``,
    calls ``mj_step`` and reads ``qpos``; ours also validates the inputs and builds a
    Measurement (with τ_o) every control period, as the Plant contract requires.

Every number printed is measured in this run; timings are CPU times of this process
(``time.process_time``: on a shared machine that is the wall time on an idle core), best of 3.
"wall/sim s" in the table is that CPU time per simulated second.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import timeit
from pathlib import Path

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parent))
from mujoco_sea import MujocoSEA  # noqa: E402

from sea_hri import load_robot  # noqa: E402
from sea_hri.sim.plant import ElasticJointPlant, PlantConfig  # noqa: E402
from sea_hri.model.robot import TASK_KINDS  # noqa: E402

BENCH_SEA = {"K": 2000.0, "B": 0.5, "D_theta": 2.0, "D_q": 1.0}
CONTROL_DT = 1e-3
DURATION = 3.0
REF_DIV = 64
OURS = [("rk4", 1), ("rk4", 2), ("rk4", 4), ("rk4", 10), ("heun", 4), ("heun", 10), ("heun", 20),
        ("symplectic_euler", 10), ("symplectic_euler", 100)]
MUJOCO_DIVS = [1, 2, 3, 4, 5, 6, 8, 10, 12, 16, 20, 32]
REPEATS = 3


def bench_robot(name: str) -> object:
    robot = load_robot(name)
    return robot.with_sea(robot.sea.replace(**BENCH_SEA))


#: The clock of every timing: this process's CPU time. The machine is shared (2 cores, other jobs);
#: CPU time is what the wall time is on an idle core, and does not count time spent descheduled.
#: (The code is single-threaded, MuJoCo's mj_step too.)
CLOCK = time.process_time


def best(fn, number: int) -> float:
    """Best-of-REPEATS CPU time per call [s]."""
    return min(timeit.repeat(fn, number=number, repeat=REPEATS, timer=CLOCK)) / number


# -- (a) ------------------------------------------------------------------------------------------
def step_costs(robot) -> dict[str, float]:
    """Per-call costs [s]. The plant is held in a static equilibrium *with* the force applied
    (τ = K(θ − q) = g(q0) − J(q0)ᵀ f_e), so every call is timed at the same state."""
    n, m = robot.n, robot.m
    model, data = robot.model, robot.model.createData()
    q, v = robot.q0.copy(), np.zeros(n)
    f_e = np.full(m, 1.0)
    fid = model.getFrameId(robot.task.frame)
    J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)[list(TASK_KINDS[robot.task.kind])]
    N = 20000
    tau_g = robot.gravity(q)
    out = {"aba": best(lambda: pin.aba(model, data, q, v, tau_g), N)}
    out["jac"] = best(lambda: pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED), N)
    for label, force in (("nof", None), ("f", f_e)):
        tau = tau_g if force is None else tau_g - J.T @ force
        theta = q + tau / robot.sea.K
        p1 = ElasticJointPlant(robot, PlantConfig(control_dt_s=1e-4, dt_s=1e-4))
        p10 = ElasticJointPlant(robot, PlantConfig(control_dt_s=1e-3, dt_s=1e-4))
        p100 = ElasticJointPlant(robot, PlantConfig(control_dt_s=1e-2, dt_s=1e-4))
        for p in (p1, p10, p100):
            p.reset(q, theta=theta)
        out[f"step1_{label}"] = best(lambda: p1.step(tau, force), N // 4)
        out[f"step10_{label}"] = best(lambda: p10.step(tau, force), N // 20)
        # one substep: a step of 100 substeps / 100 (an upper bound: it carries 1 % of the
        # per-step validation and Measurement cost)
        out[f"sub_{label}"] = best(lambda: p100.step(tau, force), N // 200) / 100.0
        drift = max(np.abs(p.q - q).max() for p in (p1, p10, p100))
        assert drift < 1e-6, f"{robot.name}: the timing state drifted by {drift} rad"
    return out


def print_costs(name: str, c: dict[str, float]) -> list[str]:
    us = 1e6
    raw_nof, raw_f = 4 * c["aba"], 4 * (c["aba"] + c["jac"])
    rows = [
        ("RK4 substep, f_e = None", c["sub_nof"], raw_nof, "4 aba"),
        ("RK4 substep, f_e != 0", c["sub_f"], raw_f, "4 aba + 4 jac"),
        ("control step, 1 substep, f_e = None", c["step1_nof"], raw_nof, "4 aba"),
        ("control step, 1 substep, f_e != 0", c["step1_f"], raw_f, "4 aba + 4 jac"),
        ("control step, 10 substeps, f_e = None", c["step10_nof"], 10 * raw_nof, "40 aba"),
        ("control step, 10 substeps, f_e != 0", c["step10_f"], 10 * raw_f, "40 aba + 40 jac"),
    ]
    print(f"\n[{name}] aba {c['aba'] * us:.2f} us, computeFrameJacobian {c['jac'] * us:.2f} us")
    print(f"  {'what':40s} {'plant [us]':>11s} {'raw pin [us]':>13s} {'ratio':>6s}  raw calls")
    verdict = []
    for what, t, raw, calls in rows:
        print(f"  {what:40s} {t * us:11.2f} {raw * us:13.2f} {t / raw:6.2f}  {calls}")
    for what, t, raw, _ in rows[:2]:
        verdict.append(f"{name}: {what}: {t / raw:.2f}x the raw Pinocchio calls "
                       f"({'met' if t / raw <= 2.0 else 'MISSED'}, target <= 2x)")
    return verdict


# -- (b), (c) ---------------------------------------------------------------------------------------
def excitation(robot) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    steps = int(round(DURATION / CONTROL_DT))
    t = np.arange(steps) * CONTROL_DT
    q0 = robot.q0.copy()
    taus = robot.gravity(q0) + 5.0 * np.sin(2 * np.pi * t[:, None] + np.arange(robot.n))
    fes = 5.0 * np.sin(np.pi * t[:, None] + np.arange(robot.m))
    return q0, np.ascontiguousarray(taus), np.ascontiguousarray(fes)


def run_ours(robot, method: str, div: int, inputs, repeats: int = 1) -> tuple[np.ndarray, float]:
    q0, taus, fes = inputs
    plant = ElasticJointPlant(robot, PlantConfig(control_dt_s=CONTROL_DT, dt_s=CONTROL_DT / div,
                                                 integrator=method))
    Q = np.empty((len(taus), robot.n))
    wall = np.inf
    for _ in range(repeats):
        plant.reset(q0)
        step = plant.step
        t0 = CLOCK()
        for k in range(len(taus)):
            Q[k] = step(taus[k], fes[k]).q
        wall = min(wall, CLOCK() - t0)
    return Q, wall


def run_mujoco(robot, div: int, inputs, repeats: int = 1) -> tuple[np.ndarray, float]:
    q0, taus, fes = inputs
    sim = MujocoSEA(robot, CONTROL_DT / div)
    theta0 = robot.static_equilibrium_theta(q0)
    Q = np.empty((len(taus), robot.n))
    wall = np.inf
    for _ in range(repeats):
        sim.reset(q0, theta0)
        step, qpos, n = sim.step, sim.data.qpos, robot.n
        t0 = CLOCK()
        for k in range(len(taus)):
            step(taus[k], fes[k], div)
            Q[k] = qpos[:n]
        wall = min(wall, CLOCK() - t0)
    return Q, wall


def max_err(Q: np.ndarray, ref: np.ndarray) -> float:
    e = np.abs(Q - ref).max()
    return float(e) if np.isfinite(e) else float("inf")


def accuracy_and_speed(name: str, robot) -> list[str]:
    inputs = excitation(robot)
    t0 = time.perf_counter()
    ref, _ = run_ours(robot, "rk4", REF_DIV, inputs)
    half, _ = run_ours(robot, "rk4", REF_DIV // 2, inputs)
    print(f"\n[{name}] reference: our RK4 at dt = {CONTROL_DT / REF_DIV:.3g} s "
          f"({time.perf_counter() - t0:.1f} s to compute); its error estimate |ref(dt) - ref(2 dt)| = "
          f"{max_err(half, ref):.1e} rad; largest |q(t) - q0| = {np.abs(ref - inputs[0]).max():.2f} rad")
    mj_ref, _ = run_mujoco(robot, REF_DIV, inputs)
    print(f"  MuJoCo RK4 at the same dt vs our reference: max |q_mj - q_ours| = {max_err(mj_ref, ref):.1e} rad")

    mj = {}
    for div in MUJOCO_DIVS:
        Q, wall = run_mujoco(robot, div, inputs)
        mj[div] = [max_err(Q, ref), wall]

    print(f"  {'integrator':18s} {'dt [s]':>9s} {'max err [rad]':>14s} {'wall/sim s':>11s} {'x real time':>11s}"
          f" | {'MuJoCo dt':>9s} {'MJ err':>9s} {'MJ wall/sim s':>13s} {'ours/MJ':>8s}")
    verdict = []
    fastest_ok = None
    for method, div in OURS:
        Q, _ = run_ours(robot, method, div, inputs)
        err = max_err(Q, ref)
        # MuJoCo's largest timestep with the same error or better ("same": within 10 %; the two
        # converged models agree to ~1e-11 rad, so errors below that cannot be matched)
        ok = [d for d in MUJOCO_DIVS if mj[d][0] <= 1.1 * err]
        match = min(ok) if ok else None
        # timing: best of REPEATS, ours and MuJoCo interleaved so that load changes hit both
        wall = w_mj = np.inf
        for _ in range(REPEATS):
            wall = min(wall, run_ours(robot, method, div, inputs)[1])
            if match is not None:
                w_mj = min(w_mj, run_mujoco(robot, match, inputs)[1])
        if match is not None:
            mj[match][1] = min(mj[match][1], w_mj)
        per_s = wall / DURATION
        line = f"  {method:18s} {CONTROL_DT / div:9.2e} {err:14.2e} {per_s:11.4f} {1 / per_s:11.1f}"
        if match is not None:
            e_mj = mj[match][0]
            line += f" | {CONTROL_DT / match:9.2e} {e_mj:9.2e} {w_mj / DURATION:13.4f} {wall / w_mj:8.2f}"
            verdict.append(f"{name}: {method} dt {CONTROL_DT / div:.1e} s (err {err:.1e} rad): ours/MuJoCo "
                           f"time at equal accuracy = {wall / w_mj:.2f} "
                           f"({'met' if wall <= w_mj else 'MISSED'}, target <= 1)")
        else:
            line += " | below the MuJoCo-vs-ours agreement floor: not comparable"
        print(line)
        if err < 1e-5 and (fastest_ok is None or per_s < fastest_ok[2]):
            fastest_ok = (method, div, per_s, err)
    print("  MuJoCo RK4 alone (one run each): " + ", ".join(
        f"dt {CONTROL_DT / d:.2e}: err {mj[d][0]:.1e}, {DURATION / mj[d][1]:.0f}x rt" for d in MUJOCO_DIVS))
    if fastest_ok is not None:
        method, div, per_s, err = fastest_ok
        verdict.append(f"{name}: fastest run with error < 1e-5 rad: {method} dt {CONTROL_DT / div:.1e} s, "
                       f"{1 / per_s:.1f}x real time (err {err:.1e} rad)"
                       + ("" if name != "panda" else f" ({'met' if 1 / per_s >= 20 else 'MISSED'}, target >= 20x)"))
    else:
        verdict.append(f"{name}: no configuration reached an error < 1e-5 rad")
    return verdict


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--robots", nargs="+", default=["two_link", "ur5", "panda"],
                        help="robot names (default: two_link ur5 panda)")
    parser.add_argument("--part", choices=["a", "bc", "all"], default="all", help="which sections to run")
    args = parser.parse_args()
    names = args.robots
    print(f"benchmark SEA parameters on every joint: {BENCH_SEA}; control {1 / CONTROL_DT:.0f} Hz, "
          f"{DURATION} s open loop; times are CPU times (time.process_time), best of {REPEATS}; "
          f"load average at start {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    verdicts = []
    robots = {name: bench_robot(name) for name in names}
    if args.part in ("a", "all"):
        print("\n(a) one plant step vs the raw Pinocchio calls it makes")
        for name in names:
            verdicts += print_costs(name, step_costs(robots[name]))
    if args.part in ("bc", "all"):
        print("\n(b)+(c) 3 s open loop: accuracy and wall time, ours vs MuJoCo RK4 at equal accuracy")
        for name in names:
            verdicts += accuracy_and_speed(name, robots[name])
    print("\ntargets:")
    for v in verdicts:
        print("  " + v)


if __name__ == "__main__":
    main()
