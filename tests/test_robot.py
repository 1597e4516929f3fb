"""Robot loading: example-robot-data entries, URDF files, reduced models, the planar chain."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import taskqp as tq
from taskqp.exceptions import JointNotFoundError, RobotNotFoundError

TWO_LINK_URDF = """<?xml version="1.0"?>
<robot name="two_link">
  <link name="base"/>
  <link name="upper">
    <inertial><origin xyz="0.25 0 0"/><mass value="1.0"/>
      <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="lower">
    <inertial><origin xyz="0.2 0 0"/><mass value="0.5"/>
      <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="tool"/>
  <joint name="shoulder" type="revolute">
    <parent link="base"/><child link="upper"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-2.0" upper="2.5" velocity="3.0" effort="10"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="upper"/><child link="lower"/><origin xyz="0.5 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1.5" upper="1.0" velocity="4.0" effort="10"/>
  </joint>
  <joint name="tool_fixed" type="fixed">
    <parent link="lower"/><child link="tool"/><origin xyz="0.4 0 0"/>
  </joint>
</robot>
"""

TWO_LINK_SRDF = """<?xml version="1.0"?>
<robot name="two_link">
  <group_state name="ready" group="arm">
    <joint name="shoulder" value="0.3"/>
    <joint name="elbow" value="-0.6"/>
  </group_state>
</robot>
"""


OUTSIDE_LIMITS_AT_Q0 = {"kinova"}


@pytest.mark.parametrize("name", sorted(tq.EXAMPLE_ROBOTS))
def test_every_example_robot_loads(name):
    robot = tq.Robot.from_example(name)
    spec = tq.EXAMPLE_ROBOTS[name]
    assert robot.nq > 0 and robot.nv > 0
    assert robot.has_floating_base == spec.floating_base
    cfg = tq.Configuration(robot)  # q0 passes the configuration checks
    np.testing.assert_array_equal(cfg.q, robot.q0)
    if spec.reference is not None:
        # an SRDF reference posture, not the neutral one
        assert not np.allclose(robot.q0, pin.neutral(robot.model))
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    inside = np.all(robot.q0 >= lo - 1e-9) and np.all(robot.q0 <= hi + 1e-9)
    # Kinova's data is inconsistent: its neutral q and its SRDF "arm_up" state
    # both put a joint outside the URDF limits.
    assert inside != (name in OUTSIDE_LIMITS_AT_Q0)


def test_panda_fingers_locked(panda):
    assert panda.nq == panda.nv == 7
    names = list(panda.model.names)
    assert "panda_finger_joint1" not in names and "panda_joint7" in names
    full = tq.Robot.from_example("panda_with_fingers")
    assert full.nq == 9


def test_lock_joints_by_name_keeps_kinematics(rng):
    full = tq.Robot.from_example("panda_with_fingers")
    reduced = full.lock_joints(["panda_finger_joint1", "panda_finger_joint2"])
    assert reduced.nq == 7
    q_arm = rng.uniform(-1.0, 1.0, 7)
    q_full = full.q0.copy()
    q_full[:7] = q_arm
    pose_full = tq.Configuration(full, q_full).get_transform_frame_to_world("panda_hand")
    pose_red = tq.Configuration(reduced, q_arm).get_transform_frame_to_world("panda_hand")
    np.testing.assert_allclose(pose_red.homogeneous, pose_full.homogeneous, atol=1e-12)


def test_lock_joints_at_a_given_posture():
    ur5 = tq.Robot.from_example("ur5")
    q_ref = np.linspace(-0.5, 0.5, ur5.nq)
    reduced = ur5.lock_joints([ur5.model.names[6]], q_ref=q_ref)  # the wrist's last joint
    assert reduced.nq == ur5.nq - 1
    np.testing.assert_allclose(reduced.q0, q_ref[:-1])


def test_unknown_joint_lists_near_names(panda):
    with pytest.raises(JointNotFoundError) as info:
        panda.lock_joints(["panda_jiont3"])
    assert "panda_jiont3" in str(info.value) and "panda_joint3" in str(info.value)


def test_unknown_example_robot_lists_near_names():
    with pytest.raises(RobotNotFoundError) as info:
        tq.Robot.from_example("pandaa")
    assert "'panda'" in str(info.value)


def test_from_urdf_in_tmp_dir(tmp_path):
    urdf = tmp_path / "two_link.urdf"
    urdf.write_text(TWO_LINK_URDF)
    srdf = tmp_path / "two_link.srdf"
    srdf.write_text(TWO_LINK_SRDF)
    robot = tq.Robot.from_urdf(urdf, srdf=srdf, reference="ready")
    assert (robot.nq, robot.nv) == (2, 2)
    np.testing.assert_allclose(robot.q0, [0.3, -0.6])
    np.testing.assert_allclose(robot.model.lowerPositionLimit, [-2.0, -1.5])
    np.testing.assert_allclose(robot.model.upperPositionLimit, [2.5, 1.0])
    np.testing.assert_allclose(robot.model.velocityLimit, [3.0, 4.0])
    q = np.array([0.7, -0.4])
    tool = tq.Configuration(robot, q).get_transform_frame_to_world("tool").translation
    expected = [
        0.5 * np.cos(q[0]) + 0.4 * np.cos(q[0] + q[1]),
        0.5 * np.sin(q[0]) + 0.4 * np.sin(q[0] + q[1]),
        0.1,
    ]
    np.testing.assert_allclose(tool, expected, atol=1e-12)

    floating = tq.Robot.from_urdf(urdf, floating_base=True)
    assert (floating.nq, floating.nv) == (9, 8) and floating.has_floating_base
    with pytest.raises(RobotNotFoundError):
        tq.Robot.from_urdf(urdf, srdf=srdf, reference="no_such_state")
    with pytest.raises(RobotNotFoundError):
        tq.Robot.from_urdf(tmp_path / "missing.urdf")


def planar_fk(theta, lengths):
    angles = np.cumsum(theta)
    return np.array([np.sum(lengths * np.cos(angles)), np.sum(lengths * np.sin(angles)), 0.0])


def test_planar_chain_geometry(rng):
    lengths = np.array([0.5, 0.3, 0.8, 0.2])
    robot = tq.Robot.planar(n_links=4, link_length=lengths, q_min=-2.0, q_max=2.0, v_max=1.5)
    assert (robot.nq, robot.nv) == (4, 4) and not robot.has_floating_base
    np.testing.assert_allclose(robot.model.lowerPositionLimit, -2.0)
    np.testing.assert_allclose(robot.model.upperPositionLimit, 2.0)
    np.testing.assert_allclose(robot.model.velocityLimit, 1.5)
    for _ in range(5):
        theta = rng.uniform(-2.0, 2.0, 4)
        cfg = tq.Configuration(robot, theta)
        pose = cfg.get_transform_frame_to_world("end_effector")
        np.testing.assert_allclose(pose.translation, planar_fk(theta, lengths), atol=1e-12)
        yaw = np.arctan2(pose.rotation[1, 0], pose.rotation[0, 0])
        assert abs(np.angle(np.exp(1j * (yaw - theta.sum())))) < 1e-12
        # joint i's frame sits at the tip of link i - 1
        third = cfg.get_transform_frame_to_world("link3").translation
        np.testing.assert_allclose(third, planar_fk(theta[:2], lengths[:2]), atol=1e-12)


def test_planar_chain_on_floating_base():
    robot = tq.Robot.planar(n_links=3, floating_base=True)
    assert (robot.nq, robot.nv) == (10, 9) and robot.has_floating_base


def test_robot_from_pin_model():
    model = tq.Robot.planar(n_links=2).model
    robot = tq.Robot(model)
    np.testing.assert_array_equal(robot.q0, pin.neutral(model))
    cfg = tq.Configuration(model)  # a bare pin.Model is accepted too
    assert cfg.nq == 2
