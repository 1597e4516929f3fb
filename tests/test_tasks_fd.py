"""Every task's Jacobian against central finite differences of its error (Panda, Talos, planar)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from _fd import random_configuration, tangent_central_difference

import taskqp as tq

ATOL = 1e-6
FRAMES = {
    "panda": ["panda_hand", "panda_link4"],
    "talos": ["gripper_left_joint", "left_sole_link"],
    "planar": ["end_effector", "link3"],
}


@pytest.fixture(params=["panda", "talos", "planar"])
def robot(request) -> tq.Robot:
    return request.getfixturevalue(request.param)


def _name(robot: tq.Robot) -> str:
    return "planar" if robot.name.startswith("planar") else robot.name


def check_task_jacobian(task, robot: tq.Robot, q: np.ndarray) -> None:
    cfg = tq.Configuration(robot, q)
    J = task.compute_jacobian(cfg)

    def error(qq):
        return task.compute_error(tq.Configuration(robot, qq))

    J_fd = tangent_central_difference(robot, q, error)
    assert J.shape == J_fd.shape
    np.testing.assert_allclose(J, J_fd, atol=ATOL)
    # rows are b = -(gain/dt) e (no feed-forward here) and A = J
    rows = task.compute_rows(cfg, 0.01)
    np.testing.assert_allclose(rows.A, J, atol=0)
    np.testing.assert_allclose(rows.b, -(task.gain / 0.01) * error(q), atol=1e-12)


def random_pose_near(pose: pin.SE3, rng: np.random.Generator) -> pin.SE3:
    return pose * pin.exp6(pin.Motion(0.3 * rng.standard_normal(6)))


def test_frame_task_jacobian(robot, rng):
    q = random_configuration(robot, rng)
    for frame in FRAMES[_name(robot)]:
        task = tq.FrameTask(frame, gain=0.5, position_cost=2.0, orientation_cost=[0.1, 0.2, 0.3])
        start = tq.Configuration(robot, random_configuration(robot, rng))
        task.set_target(random_pose_near(start.get_transform_frame_to_world(frame), rng))
        check_task_jacobian(task, robot, q)


def test_frame_task_error_is_log_of_pose_error(panda, rng):
    cfg = tq.Configuration(panda, random_configuration(panda, rng))
    target = random_pose_near(cfg.get_transform_frame_to_world("panda_hand"), rng)
    task = tq.FrameTask("panda_hand", target)
    # independent: the error twist moves the target onto the current pose
    e = task.compute_error(cfg)
    np.testing.assert_allclose(
        (target * pin.exp6(pin.Motion(e))).homogeneous,
        cfg.get_transform_frame_to_world("panda_hand").homogeneous,
        atol=1e-12,
    )
    twist = np.arange(6) * 0.1
    task.set_feedforward(twist)
    rows = task.compute_rows(cfg, 0.02)
    np.testing.assert_allclose(rows.b, twist - e / 0.02, atol=1e-12)
    np.testing.assert_allclose(rows.cost, np.ones(6))


def test_com_task_jacobian(robot, rng):
    q = random_configuration(robot, rng)
    cfg = tq.Configuration(robot, q)
    task = tq.ComTask(target=cfg.get_com_in_world() + rng.standard_normal(3) * 0.1, gain=0.8)
    check_task_jacobian(task, robot, q)


def test_com_position_against_mass_weighted_sum(robot, rng):
    q = random_configuration(robot, rng)
    cfg = tq.Configuration(robot, q)
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q)
    # Pinocchio's CoM leaves out the bodies fixed to the universe (joint 0),
    # e.g. Panda's link0: they never move, so a CoM task could not act on them.
    moving = range(1, robot.model.njoints)
    mass = sum(robot.model.inertias[j].mass for j in moving)
    com = sum(
        robot.model.inertias[j].mass * data.oMi[j].act(robot.model.inertias[j].lever)
        for j in moving
    )
    np.testing.assert_allclose(cfg.get_com_in_world(), com / mass, atol=1e-12)


@pytest.mark.parametrize("include_floating_base", [False, True])
def test_posture_task_jacobian(robot, rng, include_floating_base):
    q = random_configuration(robot, rng)
    target = random_configuration(robot, rng)
    task = tq.PostureTask(target=target, gain=0.3, include_floating_base=include_floating_base)
    check_task_jacobian(task, robot, q)
    n_rows = task.compute_jacobian(tq.Configuration(robot, q)).shape[0]
    floating = robot.has_floating_base and not include_floating_base
    assert n_rows == robot.nv - (6 if floating else 0)


def test_damping_task_rows(robot):
    cfg = tq.Configuration(robot)
    rows = tq.DampingTask(cost=0.1).compute_rows(cfg, 0.01)
    start = 6 if robot.has_floating_base else 0
    np.testing.assert_array_equal(rows.A, np.eye(robot.nv)[start:])
    np.testing.assert_array_equal(rows.b, np.zeros(robot.nv - start))
    full = tq.DampingTask(include_floating_base=True).compute_rows(cfg, 0.01)
    np.testing.assert_array_equal(full.A, np.eye(robot.nv))


def test_gradient_task_rows_follow_costs(robot, rng):
    q = random_configuration(robot, rng)
    cfg = tq.Configuration(robot, q)
    jl, post = tq.JointLimitCost(), tq.PostureCost()
    task = tq.GradientTask([(1.0, jl), (0.3, post)], alpha=0.2)
    rows = task.compute_rows(cfg, 0.01)
    np.testing.assert_array_equal(rows.A, np.eye(robot.nv))
    np.testing.assert_allclose(rows.b, -0.2 * (jl.gradient(cfg) + 0.3 * post.gradient(cfg)))


def test_linear_task_rows(rng):
    A, b = rng.standard_normal((3, 5)), rng.standard_normal(3)
    rows = tq.LinearTask(A, b, cost=[1.0, 2.0, 3.0]).compute_rows(
        tq.JointSpaceConfiguration(np.zeros(5)), 0.01
    )
    np.testing.assert_array_equal(rows.A, A)
    np.testing.assert_array_equal(rows.b, b)
    np.testing.assert_array_equal(rows.cost, [1.0, 2.0, 3.0])
