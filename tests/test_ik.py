"""taskqp.ik: convergence checked by independent forward kinematics, failures, determinism."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from _fk_checks import fk, rotation_angle, within_limits
from hypothesis import given
from hypothesis import strategies as st

import taskqp as tq
from taskqp import ik
from taskqp.exceptions import (
    ConfigurationError,
    FrameNotFoundError,
    InvalidInputError,
    ShapeError,
    TaskDefinitionError,
)


def reachable_target(robot: tq.Robot, frame: str, rng: np.random.Generator) -> pin.SE3:
    return fk(robot, ik.sample_configuration(robot, rng), frame)


# ------------------------------------------------------------------ convergence
@given(st.integers(0, 2**32 - 1))
def test_planar_position_target_reached(seed):
    robot = tq.Robot.planar(n_links=3, link_length=0.4)
    rng = np.random.default_rng(seed)
    target = reachable_target(robot, "end_effector", rng)
    task = tq.FrameTask("end_effector", target, orientation_cost=0.0)
    res = ik.solve(robot, [[task]], ik.sample_configuration(robot, rng), seed=seed)
    assert res.success, res.message
    reached = fk(robot, res.q, "end_effector")
    assert np.linalg.norm(reached.translation - target.translation) <= 1e-4
    assert within_limits(robot, res.q)
    assert [e.quantity for e in res.errors] == ["position"]
    assert res.errors[0].unit == "m"


def test_panda_6d_targets_reached_within_tolerance(panda):
    rng = np.random.default_rng(7)
    for k in range(12):
        target = reachable_target(panda, "panda_hand", rng)
        task = tq.FrameTask("panda_hand", target)
        res = ik.solve(panda, [[task]], ik.sample_configuration(panda, rng), seed=k)
        assert res.success, res.message
        reached = fk(panda, res.q, "panda_hand")
        assert np.linalg.norm(reached.translation - target.translation) <= 1e-4
        assert rotation_angle(target.rotation.T @ reached.rotation) <= 1e-3
        assert within_limits(panda, res.q)
        units = {(e.quantity, e.unit) for e in res.errors}
        assert units == {("position", "m"), ("orientation", "rad")}
        assert res.reason is ik.StopReason.CONVERGED
        # The errors reported are the ones an independent FK measures.
        assert res.error(task.name, "position") == pytest.approx(
            np.linalg.norm(reached.translation - target.translation), abs=1e-12
        )


@pytest.mark.parametrize(
    ("method", "solver", "options"),
    [
        ("weighted", None, {}),
        ("lexicographic", "daqp", {}),
        ("weighted", "proxqp", {"backend_options": {"eps_abs": 1e-9}}),
        ("nullspace", None, {"limits": [], "max_step": None}),
    ],
)
def test_any_method_and_backend_converges(panda, method, solver, options):
    rng = np.random.default_rng(17)
    target = reachable_target(panda, "panda_hand", rng)
    task = tq.FrameTask("panda_hand", target)
    res = ik.solve(panda, [[task]], seed=1, method=method, solver=solver, **options)
    assert res.success, res.message
    reached = fk(panda, res.q, "panda_hand")
    assert np.linalg.norm(reached.translation - target.translation) <= 1e-4
    assert rotation_angle(target.rotation.T @ reached.rotation) <= 1e-3


def test_per_task_tolerance_is_met(panda):
    rng = np.random.default_rng(3)
    target = reachable_target(panda, "panda_hand", rng)
    task = tq.FrameTask("panda_hand", target, name="hand")
    res = ik.solve(panda, [[task]], seed=0, tolerances={"hand": (1e-8, 1e-7)})
    assert res.success, res.message
    reached = fk(panda, res.q, "panda_hand")
    assert np.linalg.norm(reached.translation - target.translation) <= 1e-8
    assert rotation_angle(target.rotation.T @ reached.rotation) <= 1e-7


def test_restarts_rescue_starts_that_stall(panda):
    """Over fixed draws, restarts solve every target; without them some stall in a local minimum."""
    rng = np.random.default_rng(11)
    with_restarts, without = [], []
    for k in range(30):
        target = reachable_target(panda, "panda_hand", rng)
        q0 = ik.sample_configuration(panda, rng)
        task = tq.FrameTask("panda_hand", target)
        with_restarts.append(ik.solve(panda, [[task]], q0, seed=k))
        without.append(ik.solve(panda, [[task]], q0, seed=k, max_restarts=0))
    assert all(r.success for r in with_restarts)
    stalled = [r for r in without if not r.success]
    assert stalled, "every start converged alone: the draw no longer exercises restarts"
    assert all(r.restarts == 0 and r.reason is ik.StopReason.STALLED for r in stalled)
    assert any(r.restarts > 0 for r in with_restarts)


def test_talos_one_hand_reach_keeps_soles_and_com_box(talos):
    cfg = tq.Configuration(talos)
    soles = [tq.FrameTask(f, name=f) for f in ("left_sole_link", "right_sole_link")]
    for sole in soles:
        sole.set_target_from_configuration(cfg)
    left = cfg.get_transform_frame_to_world("left_sole_link").translation
    right = cfg.get_transform_frame_to_world("right_sole_link").translation
    lower = np.array([left[0] - 0.07, right[1] + 0.03, -np.inf])
    upper = np.array([left[0] + 0.07, left[1] - 0.03, np.inf])
    box = tq.ComBoxTask(lower, upper, gain=1.0, name="com box")
    start = cfg.get_transform_frame_to_world("gripper_left_base_link")
    target = pin.SE3(start.rotation, start.translation + np.array([0.2, 0.05, 0.1]))
    hand = tq.FrameTask("gripper_left_base_link", target, orientation_cost=0.0, name="hand")
    posture = tq.PostureTask(cost=1e-2, gain=0.1)
    res = ik.solve(
        talos, [[box], [hand], [posture]], constraints=soles, levels=2, seed=0,
        restart_spread=0.2, tolerances={s.name: 1e-6 for s in soles},
    )  # fmt: skip
    assert res.success, res.message
    assert np.linalg.norm(fk(talos, res.q, hand.frame).translation - target.translation) <= 1e-4
    for sole in soles:
        drift = sole.target.actInv(fk(talos, res.q, sole.frame))
        assert np.linalg.norm(drift.translation) <= 1e-6
        assert rotation_angle(drift.rotation) <= 1e-6
    com = pin.centerOfMass(talos.model, talos.model.createData(), res.q)
    assert np.all(com[:2] >= lower[:2] - 1e-4) and np.all(com[:2] <= upper[:2] + 1e-4)


def test_same_seed_same_result(panda):
    rng = np.random.default_rng(5)
    target = reachable_target(panda, "panda_hand", rng)
    q0 = ik.sample_configuration(panda, rng)
    a = ik.solve(panda, [[tq.FrameTask("panda_hand", target)]], q0, seed=42)
    b = ik.solve(panda, [[tq.FrameTask("panda_hand", target)]], q0, seed=42)
    assert np.array_equal(a.q, b.q) and a.iterations == b.iterations


# --------------------------------------------------------------------- failures
def test_unreachable_target_returns_failure_with_residual():
    """A point beyond the chain's length: the best reach is the straight arm, |p| − L short."""
    robot = tq.Robot.planar(n_links=2, link_length=0.5)
    target = pin.SE3(np.eye(3), np.array([0.9, 0.9, 0.0]))  # |p| = 1.273 m > 1 m
    task = tq.FrameTask("end_effector", target, orientation_cost=0.0)
    res = ik.solve(robot, [[task]], seed=0, max_iterations=60)
    assert not res.success
    assert res.reason in (ik.StopReason.STALLED, ik.StopReason.MAX_ITERATIONS)
    assert res.iterations <= 60
    shortfall = np.linalg.norm(target.translation) - 1.0
    residual = res.error(task.name, "position")
    assert residual >= shortfall - 1e-9  # nothing can do better (triangle inequality)
    assert residual <= shortfall + 1e-3  # and the solve got there
    assert "not converged" in res.message and "m >" in res.message


def test_bad_inputs_raise_clear_errors(panda):
    task = tq.FrameTask("panda_hand", pin.SE3.Identity())
    with pytest.raises(FrameNotFoundError, match="no_such_frame"):
        ik.solve(panda, [[tq.FrameTask("no_such_frame", pin.SE3.Identity())]])
    with pytest.raises(TaskDefinitionError, match="no target"):
        ik.solve(panda, [[tq.FrameTask("panda_hand")]])
    with pytest.raises(ConfigurationError):
        ik.solve(panda, [[task]], np.zeros(3))
    with pytest.raises(InvalidInputError, match="max_iterations"):
        ik.solve(panda, [[task]], max_iterations=0)
    with pytest.raises(InvalidInputError, match="no task with a target"):
        ik.solve(panda, [[tq.PostureTask()]])
    with pytest.raises(InvalidInputError, match="not goal tasks"):
        ik.solve(panda, [[task]], tolerances={"elbow": 1e-3})
    with pytest.raises(InvalidInputError, match="levels"):
        ik.solve(panda, [[task]], levels=3)


# ------------------------------------------------------------------------ batch
@pytest.fixture(scope="module")
def panda_targets(panda):
    rng = np.random.default_rng(21)
    return [reachable_target(panda, "panda_hand", rng) for _ in range(16)]


def test_batch_results_do_not_depend_on_workers_or_chunks(panda, panda_targets):
    stack = [[tq.FrameTask("panda_hand")]]
    one = ik.solve_batch(panda, stack, panda_targets, q_init="random", seed=9, workers=1)
    two = ik.solve_batch(panda, stack, panda_targets, q_init="random", seed=9, workers=2)
    odd = ik.solve_batch(
        panda, stack, panda_targets, q_init="random", seed=9, workers=2, chunk_size=3
    )
    assert np.array_equal(one.q, two.q) and np.array_equal(one.q, odd.q)
    assert np.array_equal(one.iterations, two.iterations)
    other_seed = ik.solve_batch(panda, stack, panda_targets, q_init="random", seed=10)
    assert not np.array_equal(one.q, other_seed.q)  # the seed does matter


def test_threads_give_the_results_of_one_worker_bit_for_bit(panda, panda_targets):
    """engine="threads": workers solve in parallel in this process, on their own copies."""
    stack = [[tq.FrameTask("panda_hand")], [tq.PostureTask(cost=1e-3)]]
    one = ik.solve_batch(panda, stack, panda_targets, q_init="random", seed=4, workers=1)
    threads = ik.solve_batch(
        panda,
        stack,
        panda_targets,
        q_init="random",
        seed=4,
        workers=3,
        engine="threads",
        chunk_size=2,
    )
    assert threads.engine == "threads" and one.engine == "serial"
    assert np.array_equal(one.q, threads.q)
    assert np.array_equal(one.iterations, threads.iterations)
    assert np.array_equal(one.success, threads.success) and one.success.all()
    for target, q in zip(panda_targets, threads.q, strict=True):  # FK, not the solver's word
        reached = fk(panda, q, "panda_hand")
        assert np.linalg.norm(reached.translation - target.translation) <= 1e-4


def test_batch_results_in_input_order(panda, panda_targets):
    stack = [[tq.FrameTask("panda_hand")]]
    batch = ik.solve_batch(panda, stack, panda_targets, seed=1, workers=2, chunk_size=1)
    assert len(batch) == len(panda_targets)
    for res, target in zip(batch, panda_targets, strict=True):
        assert res.success, res.message
        reached = fk(panda, res.q, "panda_hand")
        assert np.linalg.norm(reached.translation - target.translation) <= 1e-4


def test_batch_leaves_the_callers_tasks_alone(panda, panda_targets):
    task = tq.FrameTask("panda_hand", pin.SE3.Identity())
    ik.solve_batch(panda, [[task]], panda_targets[:2])
    assert task.target.isApprox(pin.SE3.Identity())


def test_batch_accepts_an_array_of_poses_and_named_items(panda, panda_targets):
    stack = [[tq.FrameTask("panda_hand", name="hand")]]
    poses = np.array([t.homogeneous for t in panda_targets[:3]])
    a = ik.solve_batch(panda, stack, poses, seed=2)
    b = ik.solve_batch(panda, stack, [{"hand": t} for t in panda_targets[:3]], seed=2)
    assert np.array_equal(a.q, b.q) and a.success.all()


def test_batch_bad_inputs(panda, panda_targets):
    stack = [[tq.FrameTask("panda_hand")]]
    with pytest.raises(InvalidInputError, match="empty"):
        ik.solve_batch(panda, stack, [])
    with pytest.raises(ShapeError, match=r"targets\[1\].*4x4"):
        ik.solve_batch(panda, stack, [panda_targets[0], np.zeros(3)])
    with pytest.raises(FrameNotFoundError, match="panda_hnd"):
        ik.solve_batch(panda, [[tq.FrameTask("panda_hnd")]], panda_targets[:1])
    with pytest.raises(InvalidInputError, match="not both"):
        ik.solve_batch(panda, stack, panda_targets[:1], clips=[panda_targets[:1]])
    with pytest.raises(ShapeError, match="q_init"):
        ik.solve_batch(panda, stack, panda_targets[:2], q_init=np.zeros((3, panda.nq)))
    with pytest.raises(InvalidInputError, match="workers"):
        ik.solve_batch(panda, stack, panda_targets[:1], workers=0)
    with pytest.raises(tq.exceptions.UnsupportedError, match="engine"):
        ik.solve_batch(panda, stack, panda_targets[:1], engine="dask")


def test_clip_retargeting_is_warm_started_and_continuous(panda):
    """A hand circle (1 cm per frame): every frame converges with no restart, and the joint
    velocity between frames changes smoothly (no branch jump)."""
    start = fk(panda, panda.q0, "panda_hand")
    angles = np.linspace(0.0, 2 * np.pi, 40)
    clip = [
        pin.SE3(start.rotation, start.translation + 0.06 * np.array([np.cos(a) - 1, np.sin(a), 0]))
        for a in angles
    ]
    frame_dt = 0.04  # s between frames of the clip
    [frames] = ik.solve_batch(panda, [[tq.FrameTask("panda_hand")]], clips=[clip], seed=0)
    assert all(r.success and r.restarts == 0 for r in frames)
    q = np.array([r.q for r in frames])
    v = np.diff(q, axis=0) / frame_dt  # joint velocity between frames (rad/s)
    step = np.linalg.norm(np.diff(clip_positions(clip), axis=0), axis=1).max()
    assert np.abs(v).max() * frame_dt <= 20 * step  # a joint moves ~ as far as the hand
    # Continuity: consecutive velocities differ by much less than the velocity itself.
    assert np.linalg.norm(np.diff(v, axis=0), axis=1).max() <= 0.5 * np.linalg.norm(v, axis=1).max()
    # Warm starts pay: later frames converge in a few iterations.
    assert max(r.iterations for r in frames[1:]) <= 5


def clip_positions(clip: list[pin.SE3]) -> np.ndarray:
    return np.array([T.translation for T in clip])
