"""Loading SEA robots: URDF <sea> extension, sidecars, example-robot-data, and every input error."""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from sea_hri import RobotModelError, SEAParameterError, load_robot
from sea_hri.model.loading import list_shipped_robots
from sea_hri.model.robot import SEAParameters

ONE_LINK = """<?xml version="1.0"?>
<robot name="arm">
  <link name="base"/>
  <link name="l1"><inertial><origin xyz="0.1 0 0"/><mass value="1"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="l2"><inertial><origin xyz="0.1 0 0"/><mass value="1"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="10" velocity="3"/></joint>
  <joint name="j2" type="{j2type}"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.2 0 0"/><axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="10" velocity="3"/></joint>
  <joint name="tipj" type="fixed"><parent link="l2"/><child link="tip"/><origin xyz="0.2 0 0"/></joint>
  {transmissions}
</robot>
"""


def sea_transmission(joint: str, **attrs: float) -> str:
    body = " ".join(f'{k}="{v}"' for k, v in attrs.items())
    return (
        f'<transmission name="{joint}_t"><type>transmission_interface/SimpleTransmission</type>'
        f'<joint name="{joint}"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>'
        f'<actuator name="{joint}_m"><mechanicalReduction>1</mechanicalReduction></actuator>'
        f"<sea {body}/></transmission>"
    )


def write_urdf(tmp_path: Path, transmissions: str = "", j2type: str = "revolute", name="arm.urdf") -> Path:
    path = tmp_path / name
    path.write_text(ONE_LINK.format(transmissions=transmissions, j2type=j2type))
    return path


FULL = dict(stiffness=100, rotor_inertia=0.1, rotor_damping=0.5)


def test_shipped_robots_load(two_link):
    assert set(list_shipped_robots()) >= {"two_link", "one_joint", "panda", "ur5"}
    assert two_link.n == 2 and two_link.m == 2 and two_link.task.kind == "xz"
    np.testing.assert_allclose(two_link.sea.K, [50, 50])
    np.testing.assert_allclose(two_link.sea.B, [0.2, 0.2])
    np.testing.assert_allclose(two_link.sea.D_theta, [1, 1])


def test_two_link_matches_paper_model(two_link):
    """M(q) of the URDF equals the textbook two-link matrix with the paper's numbers (V-A)."""
    l1, lc1, lc2, m1, m2, I1, I2 = 0.42, 0.21, 0.21, 2.0, 2.0, 0.5, 0.5
    for q2 in (0.0, 0.7, -1.3):
        q = np.array([0.3, q2])
        M = pin.crba(two_link.model, two_link.data, q)
        c2 = np.cos(q2)
        m11 = m1 * lc1**2 + I1 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * c2) + I2
        m12 = m2 * (lc2**2 + l1 * lc2 * c2) + I2
        m22 = m2 * lc2**2 + I2
        np.testing.assert_allclose([M[0, 0], M[0, 1], M[1, 1]], [m11, m12, m22], rtol=1e-12)
    # gravity acts in the x-z plane: horizontal arm carries (m1 lc1 + m2 (l1 + lc2)) g at joint 1
    np.testing.assert_allclose(two_link.gravity(np.zeros(2))[0], (m1 * lc1 + m2 * (l1 + lc2)) * 9.81, rtol=1e-3)


def test_erd_robots(panda, ur5):
    assert panda.n == 7 and panda.m == 3 and panda.task.frame == "panda_hand_tcp"
    assert "panda_finger_joint1" not in panda.joint_names
    assert ur5.n == 6
    np.testing.assert_allclose(panda.sea.K, 2000.0)
    assert len(panda.visual_model.geometryObjects) > 0


def test_urdf_sea_extension_and_sidecar_precedence(tmp_path):
    urdf = write_urdf(tmp_path, sea_transmission("j1", **FULL, link_damping=0.2) + sea_transmission("j2", **FULL))
    robot = load_robot(urdf, task_frame="tip", task="xy")
    np.testing.assert_allclose(robot.sea.K, [100, 100])
    np.testing.assert_allclose(robot.sea.D_q, [0.2, 0.0])
    assert np.all(np.isinf(robot.sea.tau_max))
    # a sidecar beside the URDF wins over the URDF, joint table over defaults
    (tmp_path / "arm.sea.toml").write_text(
        textwrap.dedent("""
        [defaults]
        stiffness_Nm_per_rad = 300.0
        [joints.j2]
        stiffness_Nm_per_rad = 400.0
        torque_limit_Nm = 5.0
        """)
    )
    robot = load_robot(urdf, task_frame="tip", task="xy")
    np.testing.assert_allclose(robot.sea.K, [300, 400])
    np.testing.assert_allclose(robot.sea.tau_max, [np.inf, 5.0])
    robot = load_robot(urdf, task_frame="tip", task="xy", sea_overrides={"j1": {"rotor_inertia_kgm2": 0.7}})
    np.testing.assert_allclose(robot.sea.B, [0.7, 0.1])


def test_continuous_joint(tmp_path):
    urdf = write_urdf(tmp_path, sea_transmission("j1", **FULL) + sea_transmission("j2", **FULL), j2type="continuous")
    robot = load_robot(urdf, task_frame="tip", task="xy")
    assert robot.model.nq == 3 and robot.n == 2 and robot.has_continuous_joints
    q = np.array([0.3, 2.5])
    qp = robot.configuration(q)
    np.testing.assert_allclose(qp, [0.3, np.cos(2.5), np.sin(2.5)])
    np.testing.assert_allclose(robot.coordinates(qp), q)
    assert np.isinf(robot.lower_limits[1]) and robot.lower_limits[0] == -2


def _tip(robot, q):
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.configuration(np.asarray(q, dtype=float)))
    return data.oMf[robot.model.getFrameId("tip")].translation.copy()


def test_locked_joints(tmp_path):
    """A locked joint sits at its configured value (list: 0, or its nearest limit)."""
    urdf = write_urdf(tmp_path, sea_transmission("j1", **FULL))
    robot = load_robot(urdf, task_frame="tip", task="joint", locked_joints=["j2"])
    assert robot.joint_names == ("j1",)
    np.testing.assert_allclose(_tip(robot, [0.0]), [0.4, 0.0, 0.0], atol=1e-12)
    robot = load_robot(urdf, task_frame="tip", task="joint", locked_joints={"j2": 0.5})
    np.testing.assert_allclose(_tip(robot, [0.0]), [0.2 + 0.2 * np.cos(0.5), 0.2 * np.sin(0.5), 0.0], atol=1e-12)
    with pytest.raises(RobotModelError, match=r"locked joint 'j2': value 2.5 is outside its limits \[-2.0, 2.0\]"):
        load_robot(urdf, task_frame="tip", task="joint", locked_joints={"j2": 2.5})
    with pytest.raises(RobotModelError, match=r"locked joint 'j2': value 'a'"):
        load_robot(urdf, task_frame="tip", task="joint", locked_joints={"j2": "a"})


def test_list_locked_joint_outside_zero_sits_at_its_nearest_limit(tmp_path):
    urdf = write_urdf(tmp_path, sea_transmission("j1", **FULL))
    text = urdf.read_text().replace(
        '<origin xyz="0.2 0 0"/><axis xyz="0 0 1"/><limit lower="-2" upper="2"',
        '<origin xyz="0.2 0 0"/><axis xyz="0 0 1"/><limit lower="0.3" upper="2"',
    )
    urdf.write_text(text)
    robot = load_robot(urdf, task_frame="tip", task="joint", locked_joints=["j2"])
    np.testing.assert_allclose(_tip(robot, [0.0]), [0.2 + 0.2 * np.cos(0.3), 0.2 * np.sin(0.3), 0.0], atol=1e-12)


def test_panda_fingers_locked_at_a_value(panda):
    """The description's list keeps the fingers at 0; a table holds them open at 0.03 m."""
    opened = load_robot("panda", locked_joints={"panda_finger_joint1": 0.03, "panda_finger_joint2": 0.03})
    full = pin.buildModelFromUrdf(str(panda.urdf_path))
    q = pin.neutral(full)
    q[: panda.n] = panda.q0
    for fingers, robot in ((0.0, panda), (0.03, opened)):
        q[panda.n :] = fingers
        data = full.createData()
        pin.framesForwardKinematics(full, data, q)
        expected = data.oMf[full.getFrameId("panda_leftfinger", pin.BODY)].translation
        d = robot.model.createData()
        pin.framesForwardKinematics(robot.model, d, robot.q0)
        np.testing.assert_allclose(
            d.oMf[robot.model.getFrameId("panda_leftfinger", pin.BODY)].translation, expected, atol=1e-12
        )


SEA_2000 = {"defaults": {"stiffness_Nm_per_rad": 2000.0, "rotor_inertia_kgm2": 0.5, "rotor_damping_Nms_per_rad": 2.0}}


def test_link_name_shared_by_a_fixed_joint_is_the_body():
    """z1: link and fixed joint are both called gripperStator; the task frame is the link's BODY frame."""
    import example_robot_data as erd

    robot = load_robot("z1", sea_overrides=SEA_2000, task_frame="gripperStator")
    model = robot.model
    fid = model.getFrameId("gripperStator")  # unique now: no "Several frames match"
    assert model.frames[fid].type == pin.FrameType.BODY
    assert model.frames[model.getFrameId("gripperStator_joint")].type == pin.FrameType.FIXED_JOINT
    from sea_hri import TaskKinematics

    kin = TaskKinematics(robot)
    assert kin.frame_id == fid
    raw = erd.load("z1").model
    data = raw.createData()
    q = pin.neutral(raw)
    q[: robot.n] = robot.q0
    pin.framesForwardKinematics(raw, data, q)
    kin.update(robot.q0, np.zeros(robot.n))
    np.testing.assert_allclose(kin.x, data.oMf[raw.getFrameId("gripperStator", pin.BODY)].translation, atol=1e-12)


def test_ambiguous_frame_name_is_an_error_naming_both(two_link):
    from sea_hri.model.robot import resolve_frame

    model = two_link.model.copy()
    parent = model.getFrameId("end_effector")
    for kind in (pin.OP_FRAME, pin.SENSOR):  # two frames of one name, neither a body
        model.addFrame(pin.Frame("twin", model.frames[parent].parentJoint, parent, pin.SE3.Identity(), kind))
    with pytest.raises(
        RobotModelError, match=r"frame name 'twin' is ambiguous: 2 frames match \(#\d+ OP_FRAME on joint 'joint2', #\d+ SENSOR"
    ):
        resolve_frame(model, "twin")
    with pytest.raises(RobotModelError, match=r"frame 'nope' does not exist"):
        resolve_frame(model, "nope")


def test_structurally_rank_deficient_task_is_an_error_naming_the_frame():
    """double_pendulum's last frame sits on joint2's axis: a yz task has rank 1 everywhere."""
    with pytest.raises(RobotModelError, match=r"task Jacobian of frame 'link2' \(yz, 2 coordinates\) has rank 1"):
        load_robot("double_pendulum", sea_overrides=SEA_2000, task="yz")
    with pytest.raises(RobotModelError, match=r"frame 'link2' \(position, 3 coordinates\) has rank 1"):
        load_robot("double_pendulum", sea_overrides=SEA_2000)  # 3 coordinates, 2 joints
    robot = load_robot("double_pendulum", sea_overrides=SEA_2000, task="yz", task_offset_m=[0.0, 0.0, 0.2])
    assert robot.task.frame == "link2_task_point" and robot.m == 2


def test_singular_q0_alone_is_not_refused_at_load(two_link):
    """two_link's q0 = 0 is the stretched singularity: the robot loads (the start is checked by the scenario)."""
    from sea_hri.model.kinematics import task_rank

    assert task_rank(two_link, two_link.q0) == 1 and task_rank(two_link, np.array([0.3, 1.0])) == 2


def test_task_offset_is_a_point_in_the_frame(panda, rng):
    """x = p + R offset, and J is its Jacobian (finite differences)."""
    from sea_hri import TaskKinematics

    offset = np.array([0.0, 0.05, 0.1])
    robot = load_robot("panda", task_offset_m=offset.tolist())
    assert robot.task.frame == "panda_hand_tcp_task_point"
    kin, base = TaskKinematics(robot), TaskKinematics(panda)
    q = robot.random_coordinates(rng)
    kin.update(q, np.zeros(robot.n))
    data = panda.model.createData()
    pin.framesForwardKinematics(panda.model, data, q)
    placement = data.oMf[panda.model.getFrameId("panda_hand_tcp")]
    np.testing.assert_allclose(kin.x, placement.translation + placement.rotation @ offset, atol=1e-12)
    h = 1e-6
    J_fd = np.column_stack([(kin.position(q + h * e) - kin.position(q - h * e)) / (2 * h) for e in np.eye(robot.n)])
    np.testing.assert_allclose(kin.jacobian(q), J_fd, atol=1e-7)
    assert not np.allclose(kin.jacobian(q), base.jacobian(q))
    with pytest.raises(RobotModelError, match=r"task_offset_m = \[0.1\] must be 3 finite numbers"):
        load_robot("panda", task_offset_m=[0.1])


@pytest.mark.parametrize(
    "transmissions, kwargs, match",
    [
        (sea_transmission("j1", **FULL), {}, r"joint 'j2' has no SEA stiffness"),
        (
            sea_transmission("j1", **FULL) + sea_transmission("j2", **{**FULL, "stiffness": 0}),
            {},
            r"joint 'j2': stiffness 0.0 must be > 0",
        ),
        (
            sea_transmission("j1", **FULL) + sea_transmission("j2", **{**FULL, "rotor_inertia": -1}),
            {},
            r"joint 'j2': rotor inertia -1.0 must be > 0",
        ),
        (sea_transmission("j1", **FULL) + sea_transmission("nope", **FULL), {}, r"joint 'nope', which does not exist"),
        (
            sea_transmission("j1", **FULL) + sea_transmission("j2", **FULL, spring=3),
            {},
            r"unknown <sea> attribute 'spring'",
        ),
    ],
)
def test_bad_sea_parameters(tmp_path, transmissions, kwargs, match):
    urdf = write_urdf(tmp_path, transmissions)
    with pytest.raises(SEAParameterError, match=match) as info:
        load_robot(urdf, task_frame="tip", **kwargs)
    assert "arm.urdf" in str(info.value) or "nope" in str(info.value)


def test_sidecar_errors(tmp_path):
    urdf = write_urdf(tmp_path, sea_transmission("j1", **FULL) + sea_transmission("j2", **FULL))
    side = tmp_path / "extra.toml"
    side.write_text("[joints.elbow]\nstiffness_Nm_per_rad = 1.0\n")
    with pytest.raises(SEAParameterError, match=r"extra.toml.*joint 'elbow'.*actuated joints: \['j1', 'j2'\]"):
        load_robot(urdf, task_frame="tip", sea_file=side)
    side.write_text("[defaults]\nstifness_Nm_per_rad = 1.0\n")
    with pytest.raises(SEAParameterError, match=r"extra.toml: \[defaults\]: unknown key 'stifness_Nm_per_rad'"):
        load_robot(urdf, task_frame="tip", sea_file=side)
    side.write_text("[defaults\n")
    with pytest.raises(RobotModelError, match=r"extra.toml: malformed TOML"):
        load_robot(urdf, task_frame="tip", sea_file=side)


def test_malformed_urdf_and_missing_things(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot>")
    with pytest.raises(RobotModelError, match=r"bad.urdf: malformed URDF \(XML error at line 1\)"):
        load_robot(bad)
    with pytest.raises(RobotModelError, match="URDF file not found"):
        load_robot(tmp_path / "missing.urdf")
    urdf = write_urdf(tmp_path, sea_transmission("j1", **FULL) + sea_transmission("j2", **FULL))
    with pytest.raises(RobotModelError, match=r"task frame 'hand' does not exist"):
        load_robot(urdf, task_frame="hand")
    with pytest.raises(RobotModelError, match=r"joint to lock 'grip' does not exist"):
        load_robot(urdf, task_frame="tip", locked_joints=["grip"])
    with pytest.raises(RobotModelError, match=r"unknown robot 'no_such_robot'"):
        load_robot("no_such_robot")
    with pytest.raises(RobotModelError, match=r"unknown task kind 'orientation'"):
        load_robot(urdf, task_frame="tip", task="orientation")


def test_erd_robot_without_sea_parameters_is_an_error():
    with pytest.raises(SEAParameterError, match=r"joint 'shoulder_pan_joint' has no SEA stiffness"):
        load_robot("ur3")


def test_sea_parameters_are_frozen_and_validated(two_link):
    with pytest.raises(ValueError):
        two_link.sea.K[0] = 1.0  # read-only array
    other = two_link.sea.replace(D_q=0.0)
    np.testing.assert_allclose(other.D_q, 0.0)
    with pytest.raises(SEAParameterError, match="stiffness"):
        two_link.sea.replace(K=-1.0)
    with pytest.raises(SEAParameterError, match="shape"):
        SEAParameters(("a",), K=np.ones(2), B=np.ones(1), D_theta=np.ones(1), D_q=np.ones(1), tau_max=np.ones(1))


def test_static_equilibrium_theta(two_link):
    q = np.array([0.4, -0.9])
    theta = two_link.static_equilibrium_theta(q)
    np.testing.assert_allclose(two_link.sea.K * (theta - q), two_link.gravity(q))
