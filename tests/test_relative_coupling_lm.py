"""RelativeFrameTask, JointCouplingTask, Configuration.get_transform and frame tasks'
Levenberg–Marquardt damping: Jacobians against finite differences, velocities against Pink."""

from __future__ import annotations

import numpy as np
import pytest
from _backends import KERNEL
from _fd import random_configuration, tangent_central_difference

import taskqp as tq
from taskqp.exceptions import (
    JointNotFoundError,
    ShapeError,
    TaskDefinitionError,
    UnsupportedError,
)

DT = 0.01
PAIRS = {
    "panda": ("panda_hand", "panda_link3"),
    "talos": ("gripper_left_base_link", "gripper_right_base_link"),
}


@pytest.mark.parametrize("name", ["panda", "talos"])
def test_get_transform_is_the_pose_of_source_in_dest(name, request, rng) -> None:
    robot = request.getfixturevalue(name)
    cfg = tq.Configuration(robot, random_configuration(robot, rng))
    source, dest = PAIRS[name]
    T = cfg.get_transform(source, dest)
    # Composition with dest's world pose gives source's world pose, as 4x4 matrices.
    np.testing.assert_allclose(
        cfg.get_transform_frame_to_world(dest).homogeneous @ T.homogeneous,
        cfg.get_transform_frame_to_world(source).homogeneous,
        atol=1e-12,
    )


@pytest.mark.parametrize("name", ["panda", "talos"])
def test_relative_frame_jacobian_matches_finite_differences(name, request, rng) -> None:
    robot = request.getfixturevalue(name)
    frame, root = PAIRS[name]
    task = tq.RelativeFrameTask(frame, root, gain=0.5)
    q = random_configuration(robot, rng)
    goal = tq.Configuration(robot, random_configuration(robot, rng))
    task.set_target_from_configuration(goal)
    cfg = tq.Configuration(robot, q)
    J = task.compute_jacobian(cfg)
    J_fd = tangent_central_difference(
        robot, q, lambda qq: task.compute_error(tq.Configuration(robot, qq))
    )
    np.testing.assert_allclose(J, J_fd, atol=1e-6)
    e, J2 = task.compute_error_and_jacobian(cfg)
    np.testing.assert_allclose(J2, J, atol=1e-12)
    np.testing.assert_allclose(e, task.compute_error(cfg), atol=1e-12)


def test_relative_frame_task_ignores_a_common_motion(talos) -> None:
    """Moving the floating base moves both hands alike: the relative pose and the
    Jacobian's base columns' action on it vanish."""
    task = tq.RelativeFrameTask(*PAIRS["talos"])
    cfg = tq.Configuration(talos)
    task.set_target_from_configuration(cfg)
    base = np.zeros(talos.nv)
    base[:6] = [0.3, -0.2, 0.1, 0.2, 0.4, -0.3]
    moved = tq.Configuration(talos, cfg.integrate(base, 1.0))
    np.testing.assert_allclose(task.compute_error(moved), 0.0, atol=1e-12)
    assert np.abs(task.compute_jacobian(cfg) @ base).max() < 1e-12


def test_joint_coupling_error_and_jacobian(panda, rng) -> None:
    task = tq.JointCouplingTask(["panda_joint2", "panda_joint4"], [1.0, -2.0], offset=0.3)
    q = random_configuration(panda, rng)
    cfg = tq.Configuration(panda, q)
    assert task.compute_error(cfg)[0] == pytest.approx(q[1] - 2.0 * q[3] - 0.3)
    J_fd = tangent_central_difference(
        panda, q, lambda qq: task.compute_error(tq.Configuration(panda, qq))
    )
    np.testing.assert_allclose(task.compute_jacobian(cfg), J_fd, atol=1e-8)


def test_coupled_joints_move_together_under_a_hierarchy(panda) -> None:
    cfg = tq.Configuration(panda)
    couple = tq.JointCouplingTask(["panda_joint1", "panda_joint3"], [1.0, -1.0], gain=0.5)
    hand = tq.FrameTask("panda_hand", position_cost=1.0, orientation_cost=0.0, gain=0.3)
    goal = cfg.get_transform_frame_to_world("panda_hand")
    goal.translation = goal.translation + np.array([0.05, 0.15, -0.1])
    hand.set_target(goal)
    solver = tq.Solver(tq.Stack([[couple], [hand]]))
    for _ in range(200):
        cfg.integrate_inplace(solver.solve(cfg, DT), DT)
    q = cfg.q
    assert abs(q[0] - q[2]) < 1e-6
    assert (
        np.linalg.norm(
            cfg.get_transform_frame_to_world("panda_hand").translation - goal.translation
        )
        < 1e-4
    )


def test_bad_couplings_are_named(panda) -> None:
    with pytest.raises(TaskDefinitionError, match="one ratio per joint"):
        tq.JointCouplingTask(["panda_joint1"], [1.0, 2.0])
    cfg = tq.Configuration(panda)
    with pytest.raises(JointNotFoundError, match="panda_joint9"):
        tq.JointCouplingTask(["panda_joint9"], [1.0]).compute_error(cfg)
    with pytest.raises(UnsupportedError, match="joint vector"):
        tq.JointCouplingTask(["a"], [1.0]).compute_error(tq.JointSpaceConfiguration([0.0]))
    with pytest.raises(ShapeError):
        tq.JointCouplingTask(["panda_joint1"], [[1.0, 2.0], [3.0, 4.0]])


# ------------------------------------------------------------- against Pink
pink = pytest.importorskip("pink")


def _pink_configuration(robot: tq.Robot, q: np.ndarray):
    return pink.Configuration(robot.model, robot.model.createData(), q)


@pytest.mark.parametrize("lm_damping", [0.0, 0.5, 5.0])
def test_lm_damping_and_relative_and_coupling_tasks_match_pink(panda, rng, lm_damping) -> None:
    """Pink's solve_ik and taskqp's weighted QP on the same tasks give the same velocity."""
    from pink.tasks import FrameTask, JointCouplingTask, RelativeFrameTask

    q = random_configuration(panda, rng)
    goal = tq.Configuration(panda, random_configuration(panda, rng, spread=0.6))
    configuration = _pink_configuration(panda, q)
    hand_p = FrameTask("panda_hand", position_cost=1.0, orientation_cost=0.3, lm_damping=lm_damping)
    hand_p.set_target(goal.get_transform_frame_to_world("panda_hand"))
    rel_p = RelativeFrameTask(
        "panda_link6", "panda_link2", position_cost=0.5, orientation_cost=0.2, gain=0.7
    )
    rel_p.set_target(goal.get_transform("panda_link6", "panda_link2"))
    couple_p = JointCouplingTask(
        ["panda_joint5", "panda_joint7"], [1.0, -1.0], cost=0.3, configuration=configuration
    )
    # limits=[]: none (Pink applies the model's by default, taskqp only when asked)
    v_pink = pink.solve_ik(
        configuration, [hand_p, rel_p, couple_p], DT, solver="daqp", damping=1e-12, limits=[]
    )

    hand = tq.FrameTask(
        "panda_hand", position_cost=1.0, orientation_cost=0.3, lm_damping=lm_damping
    )
    hand.set_target(goal.get_transform_frame_to_world("panda_hand"))
    rel = tq.RelativeFrameTask(
        "panda_link6", "panda_link2", position_cost=0.5, orientation_cost=0.2, gain=0.7
    )
    rel.set_target(goal.get_transform("panda_link6", "panda_link2"))
    couple = tq.JointCouplingTask(["panda_joint5", "panda_joint7"], [1.0, -1.0], cost=0.3)
    cfg = tq.Configuration(panda, q)
    for solver in ["daqp", *KERNEL]:
        v = tq.solve(
            tq.Stack([[hand, rel, couple]]),
            cfg,
            DT,
            method="weighted",
            solver=solver,
            damping=1e-12,
        )
        np.testing.assert_allclose(v, v_pink, atol=1e-6 * (1 + np.abs(v_pink).max()))


def test_lm_damping_slows_an_unreachable_target_only(panda) -> None:
    """The damped task takes a shorter step toward a far target, the same toward a near one."""
    cfg = tq.Configuration(panda)
    here = cfg.get_transform_frame_to_world("panda_hand")
    speeds = {}
    for label, offset in (("far", 2.0), ("near", 1e-4)):
        goal = here.copy()
        goal.translation = goal.translation + np.array([offset, 0.0, 0.0])
        for lm in (0.0, 1.0):
            hand = tq.FrameTask(
                "panda_hand", goal, position_cost=1.0, orientation_cost=1.0, gain=0.5, lm_damping=lm
            )
            v = tq.solve(tq.Stack([[hand]]), cfg, DT, method="weighted", solver="daqp")
            speeds[label, lm] = np.linalg.norm(v)
    assert speeds["far", 1.0] < 0.5 * speeds["far", 0.0]
    assert speeds["near", 1.0] == pytest.approx(speeds["near", 0.0], rel=1e-3)
    with pytest.raises(Exception, match="lm_damping"):
        tq.FrameTask("panda_hand", lm_damping=-1.0)
