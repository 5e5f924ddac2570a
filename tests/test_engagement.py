"""Weight shaping and the re-planned reference offset (safe re-engagement)."""

import math

import numpy as np
import pytest

from sea_hri.control.engagement import (CAPTURE, ENGAGED, RETURN, EngagementConfig, ReferenceOffset, WeightShaper,
                                        critically_damped_step)
from sea_hri.core.errors import ConfigError

DT = 1e-3


def test_critically_damped_step_is_exact():
    """One exact step equals many tiny Euler steps of x'' = ω²(u − x) − 2ω x'."""
    x, v = 0.3, -2.0
    xe, ve = x, v
    h = 1e-7
    for _ in range(int(DT / h)):
        a = 50.0 ** 2 * (1.0 - xe) - 2 * 50.0 * ve
        xe, ve = xe + h * ve, ve + h * a
    xs, vs = critically_damped_step(x, v, 1.0, 50.0, DT)
    assert xs == pytest.approx(xe, abs=1e-6) and vs == pytest.approx(ve, abs=1e-4)


def test_shaper_yields_fast_and_rises_slowly_with_consistent_derivative():
    s = WeightShaper(omega_down=160.0, omega_up=5.0, dt=DT)
    s.reset(1.0)
    ws, dws = [], []
    for _ in range(100):
        w, dw = s.update(0.0)
        ws.append(w)
        dws.append(dw)
    ws, dws = np.array(ws), np.array(dws)
    k = int(np.argmax(ws < 0.01))
    assert 0 < k * DT <= 6.64 / 160.0 + 2 * DT  # below 1 % within 43 ms
    assert np.all(np.diff(ws) <= 0) and ws.min() >= 0.0
    # samples of the exact solution from rest: w = (1 + ωt) e^{−ωt}, w' = −ω² t e^{−ωt}
    tk = DT * np.arange(100)
    np.testing.assert_allclose(ws, (1 + 160.0 * tk) * np.exp(-160.0 * tk), atol=1e-12)
    np.testing.assert_allclose(dws, -160.0 ** 2 * tk * np.exp(-160.0 * tk), atol=1e-9)
    assert np.abs(dws).max() <= 160.0 / math.e * 1.001
    # rising: monotone, no overshoot, 95 % after about 4.74/ω
    ws = [s.update(1.0)[0] for _ in range(2000)]
    assert np.all(np.diff(ws) >= 0) and max(ws) <= 1.0
    assert ws[int(4.74 / 5.0 / DT) + 5] >= 0.95 > ws[int(4.74 / 5.0 / DT) - 50]


def test_offset_capture_return_engaged_cycle():
    cfg = EngagementConfig(v_return_max=0.1, a_return_max=1.0, T_return_min_s=0.2, return_start_w=0.95)
    off = ReferenceOffset(2, cfg, DT)
    off.reset(0.0, np.zeros(2), np.zeros(2), human_present=False)
    assert off.mode == RETURN  # at_start with zero error: a trivial return
    v = np.array([0.2, -0.1])  # the arm drifts at constant velocity while the human pushes
    t = 0.0
    out = []
    for k in range(2000):
        t = k * DT
        e = v * t
        o, do, ddo = off.update(t, e, v, human_present=True, w_s=0.0)
        out.append((o.copy(), do.copy(), ddo.copy()))
    assert off.mode == CAPTURE
    o, do, ddo = out[-1]
    # velocity feed-forward: a ramp is tracked without lag (error transfer s²(s + 3ωc)/(s + ωc)³)
    np.testing.assert_allclose(e - o, 0.0, atol=1e-9)
    np.testing.assert_allclose(do, v, atol=1e-4)
    assert np.abs(out[0][2]).max() == 0.0  # o'' starts at 0: no step in q''_r
    # derivative consistency of the capture filter
    os_ = np.array([x[0] for x in out])
    dos = np.array([x[1] for x in out])
    np.testing.assert_allclose(np.diff(os_, axis=0) / DT, dos[1:], atol=1e-3)
    # release with w_s high: quintic return to zero at bounded speed
    t0 = t
    d = np.linalg.norm(off.o)
    rets = []
    while off.mode != ENGAGED:
        t += DT
        o, do, ddo = off.update(t, np.zeros(2), np.zeros(2), human_present=False, w_s=1.0)
        rets.append((o.copy(), do.copy()))
    T = t - t0
    assert T == pytest.approx(max(0.2, 1.875 * d / 0.1, math.sqrt(5.7735 * d / 1.0)), abs=3 * DT)
    speeds = [np.linalg.norm(x[1]) for x in rets]
    assert max(speeds) <= 0.1 * 1.1 + np.linalg.norm(v)  # started moving at v
    np.testing.assert_allclose(off.o, 0.0)


def _capture(cfg: EngagementConfig, w_ref: tuple[float, float], steps: int = 400) -> np.ndarray:
    """o, o', o'' of a capture of an arm drifting with a constant acceleration, reference weight held."""
    off = ReferenceOffset(2, cfg, DT)
    off.reset(0.0, np.zeros(2), np.zeros(2), human_present=True)
    a = np.array([0.5, -0.3])
    out = [np.concatenate(off.update(k * DT, 0.5 * a * (k * DT) ** 2, a * k * DT, True, 0.0, None, w_ref))
           for k in range(steps)]
    return np.array(out)


def test_capture_bandwidth_follows_the_reference_weight():
    """``omega_capture_push_rad_s`` (ω_p): ω_p + (ω_c − ω_p)(1 − w_r) unless w_r rises, then ω_c."""
    push = EngagementConfig(omega_capture_rad_s=20.0, omega_capture_push_rad_s=5.0)
    fixed = {w: EngagementConfig(omega_capture_rad_s=w, omega_capture_push_rad_s=None) for w in (5.0, 12.5, 20.0)}
    np.testing.assert_array_equal(_capture(push, (1.0, 0.0)), _capture(fixed[5.0], (1.0, 0.0)))  # push starts
    np.testing.assert_array_equal(_capture(push, (0.5, -3.0)), _capture(fixed[12.5], (0.5, -3.0)))
    np.testing.assert_array_equal(_capture(push, (0.0, 0.0)), _capture(fixed[20.0], (0.0, 0.0)))  # in charge
    np.testing.assert_array_equal(_capture(push, (0.9, 2.0)), _capture(fixed[20.0], (0.9, 2.0)))  # release
    # the bandwidth matters: ω_c = 5 lags the arm more than 20 (lag 3 e''/ω_c² of a constant acceleration)
    lag5, lag20 = (np.abs(_capture(fixed[w], (1.0, 0.0))[-1, :2] - 0.5 * np.array([0.5, -0.3]) * (399 * DT) ** 2)
                   for w in (5.0, 20.0))
    assert np.all(lag5 > 5.0 * lag20)
    with pytest.raises(ConfigError, match="omega_capture_push_rad_s"):
        EngagementConfig(omega_capture_push_rad_s=0.0)
    for name in ("omega_capture_rad_s", "omega_capture_push_rad_s"):  # the filter's step diverges above ω dt ~0.55
        with pytest.raises(ConfigError, match=f"{name} = 1000.0 rad/s is too fast"):
            ReferenceOffset(2, EngagementConfig(**{name: 1000.0}), DT)
    ReferenceOffset(2, EngagementConfig(omega_capture_rad_s=0.4 / DT, omega_capture_push_rad_s=0.4 / DT), DT)


def test_bad_engagement_config():
    with pytest.raises(ConfigError, match="omega_down_rad_s"):
        EngagementConfig(omega_down_rad_s=0.0)
    with pytest.raises(ConfigError, match="return_start_w"):
        EngagementConfig(return_start_w=1.5)


def test_return_blends_from_the_arm_to_the_moving_path():
    """The return: x_ref = (1 − s) A + s x_d from the captured state to a moving path, C² at both ends
    (o'' continuous), o' the derivative of o, and x_ref between the anchor and the path (never beyond them)."""
    cfg = EngagementConfig(v_return_max=0.25, a_return_max=0.5, T_return_min_s=0.5, return_start_w=0.95)
    off = ReferenceOffset(2, cfg, DT)

    def path(t):  # a circle of radius 0.2 m at 0.5 rad/s, as (63)
        c, s_ = np.cos(0.5 * t), np.sin(0.5 * t)
        return (np.array([0.2 + 0.2 * s_, 0.4 + 0.2 * c]), np.array([0.1 * c, -0.1 * s_]),
                np.array([-0.05 * s_, -0.05 * c]))

    x_arm, v_arm = np.array([0.7, 0.2]), np.array([0.05, -0.02])  # where the human left it, still moving
    t = 0.0
    for k in range(400):  # capture the moving arm
        t = k * DT
        xd, dxd, ddxd = path(t)
        x = x_arm + v_arm * t
        off.update(t, x - xd, v_arm - dxd, True, 0.0, path(t))
    before = off.ddo.copy()
    rows = []
    while True:
        t += DT
        o, do, ddo = (v.copy() for v in off.update(t, np.zeros(2), np.zeros(2), False, 1.0, path(t)))
        rows.append((t, o, do, ddo))
        if off.mode == ENGAGED:
            break
    assert rows[0][0] - 400 * DT < 2 * DT and off.T > 2.0
    np.testing.assert_allclose(rows[0][3], before, atol=0.05)  # o'' continuous at the start of the return
    ts = np.array([r[0] for r in rows])
    os_ = np.array([r[1] for r in rows])
    dos = np.array([r[2] for r in rows])
    np.testing.assert_allclose(np.gradient(os_, ts, axis=0)[1:-2], dos[1:-2], atol=2e-4)
    np.testing.assert_allclose(os_[-2], 0.0, atol=1e-6)
    np.testing.assert_allclose(dos[-2], 0.0, atol=1e-4)
    # x_ref within the circle of the workspace that holds the start and the path (radius 0.75 m about the base)
    x_ref = os_ + np.array([path(t_)[0] for t_ in ts])
    assert np.linalg.norm(x_ref, axis=1).max() < 0.75


def test_capture_only_while_the_human_is_in_charge():
    """A light touch (raw w above capture_below_w) does not re-plan the reference."""
    from sea_hri import load_robot
    from sea_hri.control import ControllerConfig, HRIController
    from sea_hri.control.trajectory import paper_circle
    from sea_hri.core.measurement import Measurement

    robot = load_robot("two_link")
    ctl = HRIController(robot, paper_circle(), ControllerConfig(engagement=EngagementConfig(at_start=False)))
    q = np.array([0.776, 1.057])
    theta = robot.static_equilibrium_theta(q)
    ctl.reset(Measurement(0.0, q, np.zeros(2), theta, np.zeros(2), np.zeros(2)))
    light = np.array([1.5, 0.0])  # 1.5 N: inside the band (1.4, 2) N of R = 2, κ = 0.7: w ≈ 0.97
    for k in range(1, 50):
        ctl.step(Measurement(k * DT, q, np.zeros(2), theta, np.zeros(2), light))
    assert 0.5 < ctl.w_raw < 1.0 and ctl.offset.mode == ENGAGED
    for k in range(50, 100):
        ctl.step(Measurement(k * DT, q, np.zeros(2), theta, np.zeros(2), 3 * light))
    assert ctl.w_raw == 0.0 and ctl.offset.mode == CAPTURE
