"""Panda (7 joints, 3-D position task, shipped SEAs K = 2000, B = 0.5, D_θ = 2, D_q = 1):
track a circle, get pushed off by a human, come back; safety figures; null space bounded.

Gains (they meet (34) and (62) for K = 2000 N·m/rad and D_q ≥ 1 N·m·s/rad, so the controller
is built without ``allow_unstable_gains``):

* ``K_q = 25 diag M(q0)`` per joint (from the nominal URDF model): the link loop
  ``M s_q' + (C + D_q + K_q) s_q`` then has a bandwidth of about 25 rad/s on every joint;
  a uniform ``K_q = 20`` asks 3000 rad/s of the light wrist (M_77 = 0.0067 kg·m²), beyond
  what a 1 kHz loop on a 500+ rad/s link mode can give, and chatters at the torque limit;
* ``α_θ = 100``, ``K_θ = 150``: ``α_θ² K_θ D_q = 1.5e6 > K²/4 = 1e6`` (34);
* ``β = 1000``, ``K_e = 1e4``: (62) holds (``check_gains``); observer poles ``s² + βs + K_e/B`` at −20 and
  −980 rad/s. ``β = 500`` (poles −45, −455) also meets (62), but its sampled loop has a 76 Hz mode of damping
  ratio −0.053 where the circle brings joints 1 and 3 near alignment (18-22 s into a run): the torque bursts
  to the limit there, after the 10 s the runs below last (``benchmarks/robustness.py --robot panda
  --no-sensors --duration 26 --true-model``);
* ``R = 5 N`` (κ = 0.7): the light-touch band is 3.5–5 N.
"""

from __future__ import annotations

import numpy as np
import pytest

from sea_hri import load_robot
from sea_hri.app.robustness import PUSH_TIMES_S, panda_gains, panda_push, panda_trajectory
from sea_hri.control import ControllerConfig, HRIController, check_gains
from sea_hri.control.tuning import closed_loop_modes
from sea_hri.model.kinematics import TaskKinematics, damped_pinv
from sea_hri.model.regressor import true_parameters
from sea_hri.sim.plant import ElasticJointPlant, PlantConfig
from sea_hri.sim.simulation import simulate

T1, T2 = PUSH_TIMES_S["panda"]  # push (0, 6, 0) N with 4 ms ramps (3.0 s, 3.5 s)


def run_panda(duration: float = 10.0, **config):
    robot = load_robot("panda")
    plant = ElasticJointPlant(robot, PlantConfig())
    m0 = plant.reset(robot.q0)
    cfg = ControllerConfig(gains=panda_gains(robot), D_q_lower_bound=1.0, **config)
    ctl = HRIController(robot, panda_trajectory(robot), cfg, psi_q0=true_parameters(robot))
    log = simulate(plant, ctl, panda_push(), duration, measurement=m0)
    return robot, log


def null_space_deviation(robot, log, every: int = 10) -> np.ndarray:
    """‖(I − J⁺J)(q − q_rest)‖ [rad], the self-motion away from the rest posture ``q_rest = q0``."""
    kin = TaskKinematics(robot)
    out = []
    for k in range(0, log.t.size, every):
        kin.update(log.q[k], log.dq[k])
        J = kin.J
        out.append(np.linalg.norm((np.eye(robot.n) - damped_pinv(J, 0.0) @ J) @ (log.q[k] - robot.q0)))
    return np.array(out)


@pytest.fixture(scope="module")
def panda_run():
    return run_panda()


def test_panda_gains_meet_the_conditions():
    robot = load_robot("panda")
    assert check_gains(panda_gains(robot), robot.sea.K, 1.0).ok


#: Where the circle run brings joints 1 and 3 near alignment (18.75 s); None: the start, ``robot.q0``.
ALIGNED_Q = (-0.02, -0.43, 0.0, -2.57, -0.01, 1.73, 0.79)


@pytest.mark.parametrize("q", (None, ALIGNED_Q), ids=("q0", "aligned"))
def test_panda_gains_damp_every_mode_of_the_sampled_loop(q):
    """The 1 kHz loop of the Panda gains (exact model, no latency) is damped along the circle: measured
    least damping ratio 0.206 (q0) and 0.204 (aligned); with ``β = 500``: 0.078 and −0.053."""
    robot = load_robot("panda")
    least = closed_loop_modes(robot, panda_gains(robot), 1e-3, [robot.q0 if q is None else np.array(q)])[0]
    assert least.damping_ratio > 0.1, least


def test_panda_tracks_yields_and_comes_back(panda_run):
    robot, log = panda_run
    assert not log.diverged
    err = np.linalg.norm(log.x - log.x_d, axis=1)
    t = log.t
    assert err[(t > 1.0) & (t < T1)].max() < 1e-3
    hit = t[(t > T1) & (log.w <= 0.01)][0]
    assert hit - T1 <= 0.05
    assert err[(t > T2) & (t < T2 + 0.5)].max() > 0.1  # pushed more than 10 cm off the path
    assert err[-1] < 1e-3  # and back on it
    assert np.abs(log.e_o).max() < 0.2


def test_panda_push_and_release_torques(panda_run):
    _, log = panda_run
    t = log.t
    # measured: push peak 27.6, step 6.06 N·m; release peak 25.8, step 3.32 N·m
    for (a, b), peak, step in (((T1 - 0.05, T1 + 0.45), 55.0, 11.0), ((T2 - 0.05, t[-1]), 52.0, 6.6)):
        s = (t >= a) & (t < b)
        assert np.abs(log.tau[s]).max() < peak
        assert np.abs(np.diff(log.tau[s], axis=0)).max() < step


def test_panda_null_space_stays_bounded(panda_run):
    robot, log = panda_run
    nu = null_space_deviation(robot, log)
    assert nu.max() < 1.0  # the push moves the self-motion (about 0.5 rad) ...
    assert nu[-1] < 0.05 and nu[-1] < 0.1 * nu.max()  # ... and the posture term brings it back


@pytest.mark.slow
def test_panda_without_posture_term_keeps_the_self_motion():
    robot, log = run_panda(null_space_gain_per_s=0.0)
    assert not log.diverged
    nu = null_space_deviation(robot, log)
    assert nu[-1] > 0.05  # no drift back: the null space keeps what the human did


def _figures() -> None:  # pragma: no cover - run as a script to print the report's table
    """Print the Panda safety figures (``python tests/test_panda_hri.py``)."""
    for label, cfg in (("safe re-engagement", {}), ("printed re-engagement", {"safe_reengagement": False})):
        robot, log = run_panda(**cfg)
        t, err = log.t, np.linalg.norm(log.x - log.x_d, axis=1)
        figs = []
        for a, b in ((T1 - 0.05, T1 + 0.45), (T2 - 0.05, t[-1])):
            s = (t >= a) & (t < b)
            figs += [np.abs(log.tau[s]).max(), np.abs(np.diff(log.tau[s], axis=0)).max()]
        hit = t[(t > T1) & (log.w <= 0.01)]
        nu = null_space_deviation(robot, log)
        print(f"panda {label:22s} track {err[(t > 1) & (t < T1)].max() * 1e3:.3f} mm, yield "
              f"{(hit[0] - T1) * 1e3:.0f} ms, push peak {figs[0]:.1f} N·m step {figs[1]:.2f}, release peak "
              f"{figs[2]:.1f} step {figs[3]:.2f}, max off path {err.max():.3f} m, end {err[-1] * 1e3:.3f} mm, "
              f"max e_o {np.abs(log.e_o).max():.4f} rad, null space max {nu.max():.3f} end {nu[-1]:.3f} rad, "
              f"diverged {log.diverged_at_s}")


if __name__ == "__main__":  # pragma: no cover
    _figures()
