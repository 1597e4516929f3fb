"""The kernel's SE(3) log and its Jacobian, and the frame rows it writes into a layout.

Checked against Pinocchio (log6, and Jlog6 where Pinocchio is accurate), against
central differences of the log (Jlog6, at every angle), and the batched rows
against FrameTask's own rows built from Pinocchio's frame Jacobian.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from _reference import level_equality_rows

import taskqp as tq
from taskqp import kernel
from taskqp.kernel import step as step_kernel

pytestmark = pytest.mark.skipif(not kernel.available(), reason="the kernel is not built here")


def _poses(rng: np.random.Generator, count: int) -> list[pin.SE3]:
    """Random poses, a third near the identity, a third near a half turn."""
    out = []
    for k in range(count):
        p = rng.standard_normal(3)
        axis = rng.standard_normal(3)
        axis /= np.linalg.norm(axis)
        if k % 3 == 0:
            angle = 10 ** rng.uniform(-9, 0)
        elif k % 3 == 1:
            angle = np.pi - 10 ** rng.uniform(-6, -0.5)
        else:
            angle = rng.uniform(0, np.pi)
        out.append(pin.exp6(pin.Motion(np.concatenate([p, angle * axis]))))
    return out


def test_log6_equals_pinocchio(rng):
    K = kernel.module()
    for M in _poses(rng, 600):
        np.testing.assert_allclose(K.log6(M.homogeneous), pin.log6(M).vector, atol=1e-9)


def test_log6_inverts_exp6(rng):
    K = kernel.module()
    for M in _poses(rng, 300):
        back = pin.exp6(pin.Motion(K.log6(M.homogeneous)))
        np.testing.assert_allclose(back.homogeneous, M.homogeneous, atol=1e-10)


def test_jlog6_equals_central_differences_at_every_angle(rng):
    """d log6(M exp6(δ))/dδ by central differences of Pinocchio's log6 (step 1e-6)."""
    K = kernel.module()
    h = 1e-6
    for M in _poses(rng, 150):
        if np.pi - np.linalg.norm(pin.log6(M).angular) < 0.1:
            # Near a half turn the log's higher derivatives grow like 1/(π − θ)³, and so
            # does the differences' error; Pinocchio covers that range in the next test.
            continue
        J = K.jlog6(M.homogeneous)
        fd = np.empty((6, 6))
        for i in range(6):
            d = np.zeros(6)
            d[i] = h
            plus = pin.log6(M * pin.exp6(pin.Motion(d))).vector
            minus = pin.log6(M * pin.exp6(pin.Motion(-d))).vector
            fd[:, i] = (plus - minus) / (2 * h)
        np.testing.assert_allclose(J, fd, atol=1e-7 * (1 + np.abs(fd).max()))


def test_jlog6_equals_pinocchio_away_from_its_small_angle_switch(rng):
    K = kernel.module()
    for M in _poses(rng, 600):
        angle = np.linalg.norm(pin.log6(M).angular)
        if 1e-6 < angle < 1e-2:
            continue  # Pinocchio's own Jlog6 loses up to ~3e-6 there (see tasks/frame.py)
        J, Jp = K.jlog6(M.homogeneous), pin.Jlog6(M)
        np.testing.assert_allclose(J, Jp, atol=1e-9 * (1 + np.abs(Jp).max()))


@pytest.mark.parametrize("one_call", [False, True])
@pytest.mark.parametrize("robot_name", ["talos", "panda"])
def test_batched_frame_rows_equal_frame_task_rows(robot_name, one_call, rng, request):
    """The layout's frame blocks (kernel) against FrameTask's rows (Pinocchio's Jacobian).

    ``one_call``: the rows written by the one-call step from its own kinematics, else
    by the kernel's frame batch from pin's (Python) kinematics.
    """
    if one_call and not step_kernel.available():
        pytest.skip(f"the one-call step is not in use: {step_kernel.reason()}")
    robot = request.getfixturevalue(robot_name)
    frames = (
        ["left_sole_link", "gripper_left_joint", "torso_2_link", "base_link"]
        if robot_name == "talos"
        else ["panda_hand", "panda_link4"]
    )
    frames = [f for f in frames if robot.model.existFrame(f)]
    assert len(frames) >= 2
    cfg = tq.Configuration(robot)
    tasks = []
    for k, frame in enumerate(frames):
        task = tq.FrameTask(
            frame,
            position_cost=0.0 if k == 1 else 1.0 + k,  # one task with only its orientation rows
            orientation_cost=0.5,
            gain=0.3 + 0.2 * k,
        )
        target = cfg.get_transform_frame_to_world(frame)
        target.translation += rng.uniform(-0.1, 0.1, 3)
        target.rotation = target.rotation @ pin.exp3(rng.uniform(-0.3, 0.3, 3))
        task.set_target(target)
        if k == 0:
            task.set_feedforward(rng.standard_normal(6))
        tasks.append(task)
    stack = tq.Stack([tasks[:1], tasks[1:]])
    solver = tq.Solver(stack, limits=[tq.VelocityLimit()], one_call=one_call)
    dt = 0.01
    for _ in range(5):
        q = pin.randomConfiguration(robot.model, -np.ones(robot.model.nq), np.ones(robot.model.nq))
        q = np.clip(q, robot.model.lowerPositionLimit, robot.model.upperPositionLimit)
        cfg.update(q)
        solver.solve(cfg, dt)
        layout = solver.layout
        if one_call:
            plan = solver._impl.plan
            assert plan is not None and len(plan.frames) == len(tasks) and not plan.mixed
        else:
            assert layout._frames is not None and len(layout._frames.tasks) == len(tasks)
        for k, level in enumerate(stack):
            A_ref, b_ref, _ = level_equality_rows(level, cfg, dt)
            A, b = layout.level(k).weighted
            np.testing.assert_allclose(A, A_ref, atol=1e-12 * (1 + np.abs(A_ref).max()))
            np.testing.assert_allclose(b, b_ref, atol=1e-12 * (1 + np.abs(b_ref).max()))


def test_a_target_changed_in_place_is_read(panda):
    """The batch reads the target each step, as FrameTask does: in-place edits count."""
    cfg = tq.Configuration(panda)
    task = tq.FrameTask("panda_hand")
    task.set_target_from_configuration(cfg)
    stack = tq.Stack([[task], [tq.PostureTask(cost=0.1)]])
    solver = tq.Solver(stack, limits=[tq.VelocityLimit()])
    solver.solve(cfg, 0.01)
    task.target.translation = task.target.translation + np.array([0.02, 0.0, 0.01])
    v = solver.solve(cfg, 0.01)
    reference = tq.Solver(stack, solver="daqp", limits=[tq.VelocityLimit()]).solve(cfg, 0.01)
    np.testing.assert_allclose(v, reference, atol=1e-10)
    assert np.abs(v).max() > 1e-3  # the edit moved the hand's target: the arm moves


@pytest.mark.parametrize("one_call", [False, True])
@pytest.mark.parametrize("robot_name", ["talos", "panda"])
def test_batched_frame_rows_equal_pinocchio_rows_with_the_kernel_switched_off(
    robot_name, one_call, rng, request, monkeypatch
):
    """The kernel's frame blocks against FrameTask's rows with no compiled code at all.

    With the kernel built, FrameTask itself takes the kernel's log6 and Jlog6; here
    the reference rows are computed after switching the kernel off, so they come
    from Pinocchio alone (log6, Jlog6, the frame Jacobian), weighted in this test.
    """
    from taskqp import kernel as kernel_status

    if one_call and not step_kernel.available():
        pytest.skip(f"the one-call step is not in use: {step_kernel.reason()}")
    robot = request.getfixturevalue(robot_name)
    frames = (
        ["left_sole_link", "torso_2_link", "base_link"]
        if robot_name == "talos"
        else ["panda_hand", "panda_link4"]
    )
    cfg = tq.Configuration(robot)
    tasks = []
    for k, frame in enumerate(frames):
        # The second task has only its orientation rows: the batch drops the others.
        task = tq.FrameTask(frame, position_cost=0.0 if k == 1 else 2.0, orientation_cost=0.5)
        target = cfg.get_transform_frame_to_world(frame)
        target.translation += rng.uniform(-0.2, 0.2, 3)
        target.rotation = target.rotation @ pin.exp3(rng.uniform(-0.5, 0.5, 3))
        task.set_target(target)
        tasks.append(task)
    stack = tq.Stack([tasks])
    solver = tq.Solver(stack, one_call=one_call)
    dt = 0.01
    batched = []
    qs = []
    for _ in range(4):
        q = pin.randomConfiguration(robot.model, -np.ones(robot.model.nq), np.ones(robot.model.nq))
        q = np.clip(q, robot.model.lowerPositionLimit, robot.model.upperPositionLimit)
        cfg.update(q)
        solver.solve(cfg, dt)
        if one_call:
            plan = solver._impl.plan
            assert plan is not None and len(plan.frames) == len(tasks) and not plan.mixed
        else:
            assert solver.layout._frames is not None  # the rows did come from the kernel
        batched.append(tuple(x.copy() for x in solver.layout.level(0).weighted))
        qs.append(q)
    monkeypatch.setattr(kernel_status, "_extension", None)
    assert not kernel_status.available()
    for q, (A, b) in zip(qs, batched, strict=True):
        cfg.update(q)
        parts = [task.compute_rows(cfg, dt) for task in tasks]
        A_ref = np.vstack([(r.A * r.cost[:, None])[r.cost != 0] for r in parts])
        b_ref = np.concatenate([(r.b * r.cost)[r.cost != 0] for r in parts])
        np.testing.assert_allclose(A, A_ref, atol=1e-8 * (1 + np.abs(A_ref).max()))
        np.testing.assert_allclose(b, b_ref, atol=1e-8 * (1 + np.abs(b_ref).max()))
