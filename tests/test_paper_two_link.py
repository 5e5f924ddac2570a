"""The paper's two-link scenario (section V-A), closed loop on the SEA plant.

Setup: shipped ``two_link`` (K = 50, B = 0.2, D_θ = 1, D_q = 2.5), x-z plane, start at
x = (0.19, 0.7) m (IK, elbow q2 > 0), x_d of (63), push (64): (5, 5) N from 8.5 s, 4 ms
ramps, released at 11.6 s; paper gains; plant RK4 at 0.1 ms, control at 1 kHz; θ at static
equilibrium; nominal runs start from the true ψ_q (the "friction compensated" case), ψ^_θ = 0.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from sea_hri import load_robot
from sea_hri.app.robustness import ik_two_link
from sea_hri.control import ControllerConfig, Gains, HRIController
from sea_hri.interaction.human import NoHuman, paper_push
from sea_hri.sim.plant import ElasticJointPlant, PlantConfig
from sea_hri.model.regressor import true_parameters
from sea_hri.sim.simulation import SimulationLog, simulate
from sea_hri.control.trajectory import paper_circle

T1, T2 = 8.5, 11.6
#: Adaptation gains that converge from 50 % estimates (the paper's L_q, L_θ barely move).
ADAPTIVE_GAINS = Gains(L_q=0.2, L_theta=20.0)


def run_two_link(duration: float, *, D_q: float = 2.5, psi_scale: float = 1.0, human=None,
                 **config) -> tuple[SimulationLog, HRIController]:
    robot = load_robot("two_link")
    if D_q != 2.5:
        robot = robot.with_sea(robot.sea.replace(D_q=np.full(2, D_q)))
    plant = ElasticJointPlant(robot, PlantConfig(control_dt_s=1e-3, dt_s=1e-4, integrator="rk4"))
    m0 = plant.reset(ik_two_link(0.19, 0.7))
    psi_true = true_parameters(robot)
    config.setdefault("allow_unstable_gains", D_q < 2.04)  # (62) needs D_q > 2.03 with the paper gains
    ctl = HRIController(robot, paper_circle(), ControllerConfig(**config), psi_q0=psi_scale * psi_true)
    ctl.psi_q_true = psi_true
    log = simulate(plant, ctl, paper_push() if human is None else human, duration, measurement=m0)
    return log, ctl


def window(log: SimulationLog, a: float, b: float) -> np.ndarray:
    return (log.t >= a) & (log.t < b)


def torque_figures(log: SimulationLog, a: float, b: float) -> tuple[float, float]:
    """(peak |τ|, largest per-step |Δτ|) [N·m] over [a, b)."""
    s = window(log, a, b)
    return float(np.abs(log.tau[s]).max()), float(np.abs(np.diff(log.tau[s], axis=0)).max())


@pytest.fixture(scope="module")
def nominal():
    return run_two_link(18.0)


@pytest.fixture(scope="module")
def printed():
    """Same run with the printed law's re-engagement (w rises in ~40 ms, no re-planned reference)."""
    return run_two_link(18.0, safe_reengagement=False)


def test_start_configuration():
    robot = load_robot("two_link")
    from sea_hri.model.kinematics import TaskKinematics

    x = TaskKinematics(robot).position(ik_two_link(0.19, 0.7))
    np.testing.assert_allclose(x, [0.19, 0.7], atol=1e-12)


def test_robot_in_charge_tracking(nominal):
    log, _ = nominal
    assert not log.diverged
    err = np.linalg.norm(log.x - log.x_d, axis=1)
    assert err[window(log, 2.0, T1)].max() < 1e-3  # friction compensated (true ψ_q): < 1 mm from 2 s
    assert err[0] == pytest.approx(0.1005, abs=1e-3)  # the start is 10 cm off the path


def test_observer_error_bound(nominal):
    log, _ = nominal
    assert np.abs(log.e_o).max() < 0.025  # measured 0.0125 rad (the paper's Fig. 6(d): < 0.2)


def test_weight_leaves_and_comes_back(nominal):
    log, _ = nominal
    w = log.w
    assert np.all(w[log.t < T1] == 1.0)
    assert w[window(log, T1, T1 + 0.005)].min() < 1.0  # leaves 1 at the push
    hit = log.t[(log.t > T1) & (w <= 0.01)][0]
    assert hit - T1 <= 0.050  # yield: w at 0 (below 1 %) within 50 ms of the push
    assert w[window(log, T1 + 0.05, T2)].max() <= 0.01
    assert np.all(w[log.t > 14.0] > 0.999)  # back in charge after the release
    err = np.linalg.norm(log.x - log.x_d, axis=1)
    assert err[window(log, 10.5, T2)].min() > 0.2  # pushed far off the path (> 20 cm) ...
    assert err[-1] < 1e-3  # ... and back on it


def test_release_is_smooth_with_safe_reengagement(nominal, printed):
    log, _ = nominal
    peak, step = torque_figures(log, T2 - 0.05, log.t[-1])
    assert peak < 32.0 and step < 0.8  # measured 15.9 / 0.40 N·m
    # the printed law's re-engagement at the same release: it diverges or hits the limits
    log_p, _ = printed
    if not log_p.diverged:
        peak_p, step_p = torque_figures(log_p, T2 - 0.05, log_p.t[-1])
        assert peak_p > 3 * peak and step_p > 10 * step
    else:
        assert T2 < log_p.diverged_at_s < T2 + 1.0


def test_push_is_bounded_and_prompt(nominal):
    log, _ = nominal
    peak, step = torque_figures(log, T1 - 0.05, T1 + 0.5)
    assert peak < 48.0 and step < 10.2  # measured 23.9 / 5.05 N·m


def test_passivity_38(nominal):
    """(38): ∫ s_qᵀ τ_e ≥ V(t) − V(0), V of (58), along the run, once the known defect of the
    well-posed law is accounted for: with θ^_d'' filtered instead of the (ill-posed) exact one,
    (56) gains ``B(θ^_d''_used − d/dt θ^_d')`` and V' the term ``E' = s^_θᵀ B (θ^_d''_used − d/dt θ^_d')``.
    The test checks ``∫ s_qᵀ τ_e − (V(t) − V(0)) + E(t) ≥ −1 mJ`` (discretization) at every step.
    """
    log, ctl = nominal
    robot, S, g = ctl.robot, log.signals, ctl.config.gains
    sea = robot.sea
    psi_true = true_parameters(robot)
    Lq, Lt, Lo = g.vector("L_q", ctl.p), g.vector("L_theta", 2), g.vector("L_o", 2)
    Kt = g.vector("K_theta", 2)
    data = robot.model.createData()
    V = np.empty(log.t.size)
    for k in range(log.t.size):
        M = pin.crba(robot.model, data, log.q[k])
        M = np.triu(M) + np.triu(M, 1).T
        sq, sth = S["s_q"][k], S["s_theta"][k]
        dpsi = S["psi_q"][k] - psi_true
        dpt, dpo = S["psi_theta"][k] - sea.D_theta, S["psi_o"][k] - sea.D_theta
        dth = log.theta[k] - S["theta_d_hat"][k]
        z = log.dtheta[k] - S["eta"][k]
        V[k] = (0.5 * sq @ M @ sq + 0.5 * dpsi @ (dpsi / Lq) + 0.5 * sth @ (sea.B * sth) + 0.5 * dpt @ (dpt / Lt)
                + g.alpha_theta * dth @ (Kt * dth) + 0.5 * z @ (sea.B * z) + 0.5 * dpo @ (dpo / Lo))
    dt = 1e-3
    supplied = np.concatenate([[0.0], np.cumsum(np.einsum("ij,ij->i", S["s_q"], S["tau_e"])[:-1] * dt)])
    exact_dd = np.gradient(S["dtheta_d_hat"], dt, axis=0)
    defect = np.einsum("ij,ij->i", S["s_theta"], sea.B * (S["ddtheta_d_hat"] - exact_dd))
    E = np.concatenate([[0.0], np.cumsum(defect[:-1] * dt)])
    assert supplied[-1] > 1.0  # the human did supply energy
    slack = supplied - (V - V[0]) + E
    assert slack.min() > -1e-3


@pytest.fixture(scope="module")
def adaptive():
    """From ψ^_q(0) = 0.5 ψ_q and ψ^_θ(0) = 0 (the HRIController default), the paper's gains plus the
    normalised prediction-error term (γ_p = 5 1/s, the default), no human."""
    return run_two_link(14.0, psi_scale=0.5, human=NoHuman())


def test_adaptation_from_half_the_parameters(adaptive):
    log, ctl = adaptive
    err = np.linalg.norm(log.x - log.x_d, axis=1)
    assert err[window(log, 2.0, 4.0)].max() < 5e-3
    assert err[window(log, 10.0, 14.0)].max() < 1e-3  # < 1 mm within 10 s (measured 0.88 mm)


def test_without_the_normalised_term_the_paper_gains_barely_move():
    """γ_p = 0 (the printed composite term) with the paper's L_q = 5e-5: still > 1 cm off after 4-6 s."""
    log, _ = run_two_link(6.0, psi_scale=0.5, human=NoHuman(), gains=Gains(gamma_p=0.0))
    err = np.linalg.norm(log.x - log.x_d, axis=1)
    assert err[window(log, 4.0, 6.0)].max() > 1e-2


def test_estimates_do_not_drift_while_the_human_is_in_charge():
    """Robust (16) (tracking term scaled by w): ψ^_q stays put during the 3.1 s push; the printed
    update (c_s = 1) drifts, driven by s_q = q' (the human's motion) through the gravity regressor."""
    drift = {}
    for robust in (True, False):
        log, _ = run_two_link(T2 + 0.05, gains=ADAPTIVE_GAINS, robust_adaptation=robust)
        err = log.signals["psi_q_error_norm"]
        drift[robust] = err[log.t >= T2 - 0.01][0] - err[np.searchsorted(log.t, T1)]
    assert abs(drift[True]) < 0.01
    assert drift[False] > 10 * max(abs(drift[True]), 1e-3)


@pytest.mark.slow
@pytest.mark.parametrize("D_q", [0.5, 1.0, 2.0, 5.0, 10.0])
def test_release_for_any_link_friction(D_q):
    log, _ = run_two_link(18.0, D_q=D_q)
    assert not log.diverged
    peak, step = torque_figures(log, T2 - 0.05, log.t[-1])
    assert peak < 33.0 and step < 1.7  # measured over D_q ∈ {0.5 … 10}: 14.2–16.1 / 0.11–0.85 N·m
    assert np.abs(log.e_o).max() < 0.026  # measured 0.0119–0.0127 rad
    assert np.linalg.norm(log.x[-1] - log.x_d[-1]) < 2e-3


def _figures() -> None:  # pragma: no cover - run as a script to print the report's table
    """Print the safety figures of the two-link scenario (``python tests/test_paper_two_link.py``)."""
    def row(label: str, log: SimulationLog) -> str:
        err = np.linalg.norm(log.x - log.x_d, axis=1)
        end = log.t[-1]
        push = torque_figures(log, T1 - 0.05, min(T1 + 0.5, end)) if end > T1 else (np.nan, np.nan)
        rel = torque_figures(log, T2 - 0.05, end) if end > T2 + 0.1 else (np.nan, np.nan)
        yielded = log.t[(log.t > T1) & (log.w <= 0.01)]
        t_yield = (yielded[0] - T1) * 1e3 if yielded.size else np.nan
        track = err[window(log, 2.0, T1)].max() * 1e3
        div = f"{log.diverged_at_s:.3f}" if log.diverged else "-"
        return (f"{label:34s} {track:8.3f} {t_yield:7.1f} {push[0]:8.1f} {push[1]:8.2f} {rel[0]:8.1f} {rel[1]:8.2f} "
                f"{np.abs(log.e_o).max():7.3f} {err[-1] * 1e3:8.3f} {div:>8s}")

    print(f"{'run (two_link, paper gains, psi_q(0) true)':34s} {'dx2-8.5':>8s} {'yield':>7s} {'push pk':>8s} "
          f"{'push dt':>8s} {'rel pk':>8s} {'rel dt':>8s} {'max eo':>7s} {'dx end':>8s} {'diverged':>8s}")
    print(f"{'':34s} {'[mm]':>8s} {'[ms]':>7s} {'[N·m]':>8s} {'[N·m]':>8s} {'[N·m]':>8s} {'[N·m]':>8s} "
          f"{'[rad]':>7s} {'[mm]':>8s} {'[s]':>8s}")
    for D_q in (0.5, 1.0, 2.0, 2.5, 5.0, 10.0):
        print(row(f"D_q={D_q:<4} safe re-engagement", run_two_link(18.0, D_q=D_q)[0]))
        print(row(f"D_q={D_q:<4} printed re-engagement", run_two_link(18.0, D_q=D_q, safe_reengagement=False)[0]))
    print(row("D_q=2.5  printed law (raw w, w' diff)", run_two_link(18.0, safe_reengagement=False, w_filter="none")[0]))
    for N in (5.0, 10.0, 20.0):
        print(row(f"D_q=0.5  theta_d'' filtered N={N:g}", run_two_link(18.0, D_q=0.5, theta_d_ddot_bandwidth_rad_s=N)[0]))
    print(row("D_q=0.5  theta_d'' none", run_two_link(18.0, D_q=0.5, theta_d_ddot="none")[0]))
    for label, gains in (("paper L", Gains()), ("L_q=0.2, L_theta=20", ADAPTIVE_GAINS)):
        log, _ = run_two_link(14.0, psi_scale=0.5, human=NoHuman(), gains=gains)
        err = np.linalg.norm(log.x - log.x_d, axis=1) * 1e3
        spans = ", ".join(f"{a}-{a + 2} s: {err[window(log, a, a + 2)].max():.2f}" for a in range(2, 14, 2))
        print(f"adaptation from 50 % ({label}): max |dx| [mm] {spans}")


if __name__ == "__main__":  # pragma: no cover
    _figures()
