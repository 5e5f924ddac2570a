"""Trajectories: the paper's circle (63), sinusoid (66), constants; derivatives by finite differences."""

import numpy as np
import pytest

from sea_hri.core.errors import ConfigError
from sea_hri.control.trajectory import Circle, Constant, Sinusoid, Trajectory, paper_circle


def fd_check(traj, times, eps=1e-6):
    for t in times:
        x, dx, ddx = (a.copy() for a in traj.evaluate(t))
        xp, dxp, _ = (a.copy() for a in traj.evaluate(t + eps))
        xm, dxm, _ = (a.copy() for a in traj.evaluate(t - eps))
        np.testing.assert_allclose(dx, (xp - xm) / (2 * eps), atol=1e-7)
        np.testing.assert_allclose(ddx, (dxp - dxm) / (2 * eps), atol=1e-7)


def test_paper_circle_is_eq_63():
    traj = paper_circle()
    for t in (0.0, 1.3, 7.0):
        x, _, _ = traj.evaluate(t)
        np.testing.assert_allclose(x, [0.2 + 0.2 * np.sin(0.5 * t), 0.4 + 0.2 * np.cos(0.5 * t)], atol=1e-15)
    assert traj.m == 2 and isinstance(traj, Trajectory)
    fd_check(traj, np.linspace(0, 10, 7))


def test_3d_circle_and_derivatives():
    traj = Circle(center=(0.4, 0.0, 0.5), radius=0.1, omega=0.8, u=(0, 1, 0), v=(0, 0, 1), phase=0.3)
    x, _, _ = traj.evaluate(0.0)
    np.testing.assert_allclose(np.linalg.norm(x - traj.center), 0.1)
    assert x[0] == pytest.approx(0.4)
    fd_check(traj, np.linspace(0, 5, 5))


def test_sinusoid_is_eq_66_and_constant():
    traj = Sinusoid(offset=0.0, amplitude=0.28, omega=np.pi)
    assert traj.m == 1
    assert traj.evaluate(0.5)[0][0] == pytest.approx(0.28)
    fd_check(traj, [0.1, 0.77])
    c = Constant([1.0, 2.0])
    x, dx, ddx = c.evaluate(3.0)
    np.testing.assert_array_equal(x, [1, 2])
    assert not dx.any() and not ddx.any()


@pytest.mark.parametrize("kwargs, key", [
    (dict(center=(0, 0), radius=-1.0, omega=1.0), "radius"),
    (dict(center=(0, 0), radius=1.0, omega=float("nan")), "omega"),
    (dict(center=(0, 0, 0), radius=1.0, omega=1.0, u=(1, 0, 0), v=(2, 0, 0)), "parallel"),
    (dict(center=(0,), radius=1.0, omega=1.0), "center"),
])
def test_bad_circles(kwargs, key):
    with pytest.raises(ConfigError, match=key):
        Circle(**kwargs)
