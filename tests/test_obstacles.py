"""Obstacles and arm clearance (Pinocchio + coal) against distances computed by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sea_hri import load_robot
from sea_hri.core.errors import ConfigError
from sea_hri.model.kinematics import TaskKinematics
from sea_hri.interaction.obstacles import ClearanceMonitor, Obstacle, task_point

# two_link: link i is a cylinder of radius 0.02 m and length 0.42 m along its x axis, link 1 from the
# origin, link 2 from the elbow; joint axes -y, so q1 = pi/2 points link 1 up (+z).
R_LINK = 0.02


@pytest.fixture(scope="module")
def two_link():
    return load_robot("two_link")


def sphere(name: str, position: list[float], radius: float, **kw) -> Obstacle:
    return Obstacle(name=name, shape="sphere", position_m=np.array(position), radius_m=radius, **kw)


def test_sphere_above_straight_arm(two_link) -> None:
    ball = sphere("ball", [0.21, 0.0, 0.3], 0.05)
    monitor = ClearanceMonitor(two_link, [ball])
    d = monitor.distances(np.zeros(2))
    # link 1 lies under the ball centre: 0.3 - 0.02 - 0.05
    assert d[0] == pytest.approx(0.3 - R_LINK - 0.05, abs=1e-6)
    # link 2 starts at x = 0.42: nearest point the rim of its end cap, (0.42, 0, 0.02)
    assert d[1] == pytest.approx(math.hypot(0.42 - 0.21, 0.3 - R_LINK) - 0.05, abs=1e-6)
    value, link, name = monitor.min_distance(np.zeros(2))
    assert value == pytest.approx(0.23, abs=1e-6) and link == "link1_0" and name == "ball"


def test_box_over_second_link_and_rotated_arm(two_link) -> None:
    box = Obstacle(name="box", shape="box", position_m=np.array([0.6, 0.0, 0.3]), size_m=np.array([0.1, 0.1, 0.1]))
    monitor = ClearanceMonitor(two_link, [box])
    # the box's bottom face (z = 0.25) over link 2 (top at z = 0.02)
    assert monitor.min_distance(np.zeros(2))[0] == pytest.approx(0.25 - R_LINK, abs=1e-6)
    # arm straight up (q1 = pi/2): both links along +z; the box side x = 0.55 faces them
    d, link, _ = monitor.min_distance(np.array([math.pi / 2, 0.0]))
    assert d == pytest.approx(0.55 - R_LINK, abs=1e-6) and link == "link1_0"


def test_penetration_is_negative_and_absent_obstacles_do_not_count(two_link) -> None:
    ball = sphere("ball", [0.21, 0.0, 0.0], 0.05, appears_at_s=1.0, disappears_at_s=2.0)
    monitor = ClearanceMonitor(two_link, [ball])
    assert monitor.min_distance(np.zeros(2))[0] == pytest.approx(-(0.05 + R_LINK), abs=1e-6)
    assert monitor.min_distance(np.zeros(2), t=0.5)[0] == math.inf
    assert monitor.min_distance(np.zeros(2), t=2.0)[0] == math.inf
    assert monitor.min_distance(np.zeros(2), t=1.5)[0] < 0


def test_over_log_finds_the_minimum_and_its_time(two_link) -> None:
    ball = sphere("ball", [0.21, 0.0, 0.3], 0.05, appears_at_s=0.1)
    monitor = ClearanceMonitor(two_link, [ball])
    t = np.linspace(0.0, 1.0, 11)
    # q1 sweeps up to pi/2: at q1 the ball-centre distance to link 1's axis changes; minimum hand-computed
    q = np.column_stack([np.linspace(0.0, math.pi / 2, 11), np.zeros(11)])
    result = monitor.over_log(t, q)
    assert np.isinf(result.series_m[0])  # not yet present
    expected = []
    for q1 in q[1:, 0]:
        axis = np.array([math.cos(q1), 0.0, math.sin(q1)])
        c = np.array([0.21, 0.0, 0.3])
        s = float(np.clip(c @ axis, 0.0, 0.42))
        expected.append(np.linalg.norm(c - s * axis) - R_LINK - 0.05)
    np.testing.assert_allclose(result.series_m[1:], expected, atol=1e-6)
    k = int(np.argmin(expected)) + 1
    assert result.min_m == pytest.approx(min(expected), abs=1e-6) and result.t_s == t[k]
    assert result.per_obstacle_m["ball"] == pytest.approx(result.min_m)
    strided = monitor.over_log(t, q, stride=4)
    assert np.isfinite(strided.series_m[[4, 8, 10]]).all() and np.isinf(strided.series_m[[1, 2, 3]]).all()


def test_every_link_counts_on_panda() -> None:
    panda = load_robot("panda")
    ball = sphere("ball", [0.3, 0.0, 0.9], 0.05)  # above the shoulder, far from the hand
    monitor = ClearanceMonitor(panda, [ball])
    assert monitor.n_pairs == panda.collision_model.ngeoms
    d, link, _ = monitor.min_distance(panda.q0)
    tcp = TaskKinematics(panda).position(panda.q0)
    tcp_only = float(np.linalg.norm(tcp - ball.position_m)) - ball.radius_m
    assert link == "panda_link6_0"  # the wrist, not the end effector, is closest here
    assert 0.0 < d < tcp_only - 0.2


def test_validation_names_keys(two_link) -> None:
    with pytest.raises(ConfigError, match=r"obstacles\[2\]\.radius_m"):
        Obstacle(name="x", shape="sphere", position_m=np.zeros(3), radius_m=-1.0, key="obstacles[2]")
    with pytest.raises(ConfigError, match=r"\.size_m"):
        Obstacle(name="x", shape="box", position_m=np.zeros(3))
    with pytest.raises(ConfigError, match=r"\.shape"):
        Obstacle(name="x", shape="torus", position_m=np.zeros(3))
    with pytest.raises(ConfigError, match=r"disappears_at_s"):
        Obstacle(name="x", shape="sphere", position_m=np.zeros(3), radius_m=1.0, appears_at_s=2.0, disappears_at_s=1.0)
    with pytest.raises(ConfigError, match="unique"):
        ClearanceMonitor(two_link, [sphere("a", [0, 0, 1], 0.1), sphere("a", [0, 0, 2], 0.1)])
    with pytest.raises(ConfigError, match="joint-space task"):
        task_point(load_robot("one_joint"), np.zeros(3))
    np.testing.assert_allclose(task_point(two_link, np.array([1.0, 2.0, 3.0])), [1.0, 3.0])


def test_bounding_radius() -> None:
    box = Obstacle(name="b", shape="box", position_m=np.zeros(3), size_m=np.array([0.2, 0.2, 0.2]))
    assert box.bounding_radius_m == pytest.approx(math.sqrt(3) * 0.1)
    cap = Obstacle(name="c", shape="capsule", position_m=np.zeros(3), radius_m=0.1, length_m=0.4)
    assert cap.bounding_radius_m == pytest.approx(0.3)


def test_exact_minimum_over_a_run_with_meshes() -> None:
    """The pruned search (hull lower bounds) finds the same minimum as evaluating every sample."""
    ur5 = load_robot("ur5")
    box = Obstacle(name="box", shape="box", position_m=np.array([0.45, 0.11, 0.37]), size_m=np.full(3, 0.08),
                   appears_at_s=0.05)
    ball = sphere("ball", [0.3, -0.3, 0.5], 0.05)
    monitor = ClearanceMonitor(ur5, [box, ball])
    t = np.linspace(0.0, 1.0, 120)
    q = ur5.q0 + np.outer(np.sin(2 * np.pi * t), [0.6, 0.3, -0.4, 0.5, 0.2, 0.1])
    brute = np.array([np.where(monitor._present_mask(ti), monitor.distances(qi), np.inf) for ti, qi in zip(t, q)])
    for qi in q[::10]:
        assert np.all(monitor.lower_bounds(qi) <= monitor.distances(qi).copy() + 1e-9)
    result = monitor.over_log(t, q, stride=25)
    assert result.min_m == pytest.approx(brute.min(), abs=1e-12)
    assert result.t_s == t[np.unravel_index(np.argmin(brute), brute.shape)[0]]
    cols = np.arange(monitor.n_pairs) % ur5.collision_model.ngeoms
    for j, name in enumerate(["box", "ball"]):
        assert result.per_obstacle_m[name] == pytest.approx(brute[:, monitor._pair_obstacle == j].min(), abs=1e-12)
    assert result.link == monitor.link_names[cols[np.argmin(brute.min(axis=0))]]
    np.testing.assert_allclose(result.series_m[::25], brute.min(axis=1)[::25])
