"""The virtual hand: force limit, reaction time, grasp windows, the detour clears the obstacle."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sea_hri.core.errors import ConfigError
from sea_hri.control.trajectory import Circle, Sinusoid
from sea_hri.interaction.virtual_hand import VirtualHand, VirtualHandConfig

# a 3-D path along y, y(t) = -0.5 + sin(0.1 t) m (~0.09 m/s near the obstacle), through it at t = 5.24 s
LINE = Sinusoid(offset=(0.4, -0.5, 0.3), amplitude=(0.0, 1.0, 0.0), omega=0.1)
C = np.array([0.4, 0.0, 0.3])  # on the path: y(t) = 0 at t = arcsin(0.5)/0.1
T_HIT = math.asin(0.5) / 0.1


def hand(**kw) -> VirtualHand:
    cfg = VirtualHandConfig(**{"stiffness_N_per_m": 400.0, "damping_Ns_per_m": 40.0, "max_force_N": 40.0,
                               "reaction_time_s": 0.3, "grip_ramp_s": 0.2, "margin_m": 0.05, **kw})
    return VirtualHand(LINE, C, 0.05, cfg, appears_at_s=1.0, horizon_s=12.0)


def test_force_limit_is_honoured() -> None:
    h = hand(max_force_N=35.0)
    rng = np.random.default_rng(0)
    peak = 0.0
    for t in np.linspace(0.0, 12.0, 3001):
        x = LINE.evaluate(t)[0] + rng.normal(scale=0.5, size=3)  # far from the guide: saturates
        f = h.force(t, x, rng.normal(scale=2.0, size=3))
        peak = max(peak, float(np.linalg.norm(f)))
        assert np.linalg.norm(f) <= 35.0 * (1 + 1e-12)
    assert peak == pytest.approx(35.0, rel=1e-9)  # and it is reached (full grip, saturated)


def test_spring_damper_below_the_limit() -> None:
    h = hand()
    t = T_HIT
    g, dg = h.guide(t)
    x, dx = g - np.array([0.0, 0.01, 0.02]), dg + np.array([0.01, 0.0, 0.0])
    assert h.grip(t) == 1.0
    np.testing.assert_allclose(h.force(t, x, dx), 400.0 * (g - x) + 40.0 * (dg - dx), rtol=1e-12)


def test_reaction_time_and_windows() -> None:
    late = VirtualHand(LINE, C, 0.05, VirtualHandConfig(reaction_time_s=0.3), appears_at_s=T_HIT, horizon_s=12.0)
    assert late.windows[0][0] == pytest.approx(T_HIT + 0.3, abs=2e-3)  # already in the zone: grasp after reacting
    assert late.grip(T_HIT + 0.29) == 0.0
    h = hand()
    (t_grasp, t_release), = h.windows
    # the zone r_z = 2 (0.05 + 0.05) = 0.2 m around the obstacle axis: entered at y = -0.2
    assert LINE.evaluate(t_grasp)[0][1] == pytest.approx(-0.2, abs=2e-4)
    assert LINE.evaluate(t_release - h.config.release_hold_s)[0][1] == pytest.approx(0.2, abs=2e-4)
    assert h.grip(t_grasp - 1e-3) == 0.0 and h.grip(t_grasp + 0.2) == 1.0
    assert h.grip(t_release + 0.21) == 0.0 and h.release_time_s == pytest.approx(t_release + 0.2)
    assert np.all(h.force(t_grasp - 0.01, np.zeros(3), np.zeros(3)) == 0.0)


def test_obstacle_removed_before_the_path_gets_there() -> None:
    h = VirtualHand(LINE, C, 0.05, VirtualHandConfig(), appears_at_s=0.0, disappears_at_s=2.0, horizon_s=12.0)
    assert h.windows == [] and h.release_time_s is None


def test_detour_clears_the_inflated_obstacle() -> None:
    h = hand()
    r = 0.05 + 0.05
    for t in np.linspace(0.0, 12.0, 6001):
        g, _ = h.guide(t)
        assert np.linalg.norm(g - C) >= r - 1e-9
    g, _ = h.guide(T_HIT)
    np.testing.assert_allclose(g, C + [0.0, 0.0, h.H_m], atol=1e-9)  # over the top, along d = +z
    assert r < h.H_m < 1.1 * r


def test_guide_velocity_matches_finite_differences() -> None:
    h = hand()
    circle = Circle(center=(0.4, 0.0, 0.3), radius=0.2, omega=0.7, u=(0, 1, 0), v=(1, 0, 0))
    hc = VirtualHand(circle, np.array([0.6, 0.0, 0.3]), 0.03, VirtualHandConfig(detour_direction=(0.0, 0.3, 1.0)),
                     horizon_s=10.0)
    eps = 1e-6
    for obj, times in ((h, np.linspace(3.5, 7.0, 15)), (hc, np.linspace(-0.5, 0.5, 15))):
        for t in times:
            _, dg = obj.guide(t)
            fd = (obj.guide(t + eps)[0] - obj.guide(t - eps)[0]) / (2 * eps)
            np.testing.assert_allclose(dg, fd, atol=1e-6)


def test_config_errors_name_keys() -> None:
    with pytest.raises(ConfigError, match=r"human\.max_force_N"):
        VirtualHandConfig(max_force_N=0.0)
    with pytest.raises(ConfigError, match=r"human\.zone_factor"):
        VirtualHandConfig(zone_factor=1.0)
    with pytest.raises(ConfigError, match=r"human\.reaction_time_s"):
        VirtualHandConfig(reaction_time_s=-0.1)
    with pytest.raises(ConfigError, match=r"detour_direction"):
        VirtualHand(LINE, C, 0.05, VirtualHandConfig(detour_direction=(0.0, 1.0)), horizon_s=5.0)
    with pytest.raises(ConfigError, match="Cartesian"):
        VirtualHand(Sinusoid(0.0, 0.3, 1.0), np.zeros(1), 0.05, horizon_s=5.0)


# -- hand pushes ----------------------------------------------------------------------------------
from sea_hri.interaction.virtual_hand import HandPush, HandPushes  # noqa: E402

Q_D = Sinusoid(offset=0.0, amplitude=0.28, omega=math.pi)


def pushes() -> HandPushes:
    return HandPushes(Q_D, [HandPush(2.0, 3.0, 0.2, (0.5,)), HandPush(6.0, 7.0, 0.2, (-0.5,))],
                      stiffness=10.0, damping=0.3, max_force=3.0)


def test_hand_pushes_limit_windows_and_law() -> None:
    h = pushes()
    rng = np.random.default_rng(1)
    for t in np.linspace(0.0, 8.0, 4001):
        f = h.force(t, rng.normal(scale=2.0, size=1), rng.normal(scale=5.0, size=1))
        assert abs(f[0]) <= 3.0 * (1 + 1e-12)
        if not (2.0 <= t <= 3.0 or 6.0 <= t <= 7.0):
            assert f[0] == 0.0
    t = 2.5  # full grip, target 0.5 rad off the path
    x_h, dx_h, grip = h.target(t)
    q_d, dq_d, _ = Q_D.evaluate(t)
    np.testing.assert_allclose(x_h, q_d + 0.5) and np.testing.assert_allclose(dx_h, dq_d)
    assert grip == 1.0
    x, dx = q_d + 0.45, dq_d + 0.1
    np.testing.assert_allclose(h.force(t, x, dx), 10.0 * (x_h - x) + 0.3 * (dx_h - dx))
    assert h.target(2.9)[2] < 1.0 and h.target(3.0)[2] == 0.0  # letting go


def test_hand_push_target_velocity_matches_finite_differences() -> None:
    h = pushes()
    eps = 1e-6
    for t in (2.05, 2.1, 2.19, 2.5, 6.1):
        fd = (h.target(t + eps)[0] - h.target(t - eps)[0]) / (2 * eps)
        np.testing.assert_allclose(h.target(t)[1], fd, atol=1e-6)


def test_hand_push_errors_name_keys() -> None:
    with pytest.raises(ConfigError, match=r"human\.pushes\[1\]\.t2_s"):
        HandPush(2.0, 2.1, 0.2, (0.5,), key="human.pushes[1]")
    with pytest.raises(ConfigError, match=r"\.offset has 2 entries"):
        HandPushes(Q_D, [HandPush(2.0, 3.0, 0.2, (0.5, 0.1))], 10.0, 0.3, 3.0)
    with pytest.raises(ConfigError, match=r"human\.max_force"):
        HandPushes(Q_D, [HandPush(2.0, 3.0, 0.2, (0.5,))], 10.0, 0.3, 0.0)
