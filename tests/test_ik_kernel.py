"""ik.solve iterated in the one-call step (taskqp.ik.kernel_loop) against the Python loop.

The two loops follow the same rules from the same start and the same seeded restart
draws, so they agree on every iteration count, restart count and stop reason, and on
q to rounding; convergence is checked by an independent Pinocchio FK.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from _fk_checks import fk, rotation_angle, within_limits
from _pull_task import PullTask

import taskqp as tq
from taskqp import ik
from taskqp.exceptions import InvalidInputError
from taskqp.kernel import step as step_kernel

pytestmark = pytest.mark.skipif(
    not step_kernel.available(), reason=f"no one-call step: {step_kernel.reason()}"
)

TOL = (1e-4, 1e-3)


def both(robot, stack, q0, **options):
    """(compiled, python) results of the same solve."""
    compiled = ik.solve(robot, stack, q0, **options)
    python = ik.solve(robot, stack, q0, loop="python", **options)
    return compiled, python


def assert_same(compiled: ik.IKResult, python: ik.IKResult, q_tol: float = 1e-9) -> None:
    assert compiled.loop == "compiled" and python.loop == "python"
    assert compiled.success == python.success
    assert compiled.reason is python.reason
    assert (compiled.iterations, compiled.restarts) == (python.iterations, python.restarts)
    np.testing.assert_allclose(compiled.q, python.q, rtol=0.0, atol=q_tol)
    assert [(e.task, e.quantity, e.unit, e.level) for e in compiled.errors] == [
        (e.task, e.quantity, e.unit, e.level) for e in python.errors
    ]
    np.testing.assert_allclose(
        [e.value for e in compiled.errors], [e.value for e in python.errors], atol=1e-9
    )


# ------------------------------------------------------------------- Panda 6-D
@pytest.mark.parametrize("method", ["lexicographic", "weighted"])
def test_panda_6d_from_random_starts_matches_the_python_loop(panda, method):
    rng = np.random.default_rng(23)
    task = tq.FrameTask("panda_hand")
    restarted = 0
    for k in range(12):
        target = fk(panda, ik.sample_configuration(panda, rng), "panda_hand")
        q0 = ik.sample_configuration(panda, rng)
        task.set_target(target)
        compiled, python = both(
            panda, [[task]], q0, seed=k, method=method, tolerance=TOL, max_iterations=200
        )
        assert_same(compiled, python)
        restarted += compiled.restarts > 0
        if compiled.success:  # FK's word, not the solver's
            reached = target.actInv(fk(panda, compiled.q, "panda_hand"))
            assert np.linalg.norm(reached.translation) <= TOL[0]
            assert rotation_angle(reached.rotation) <= TOL[1]
        assert within_limits(panda, compiled.q)
    assert restarted, "no case restarted: the draw no longer exercises the restarts"


def test_panda_with_posture_level_and_no_line_search(panda):
    rng = np.random.default_rng(3)
    hand = tq.FrameTask("panda_hand", position_cost=1.0, orientation_cost=0.5)
    posture = tq.PostureTask(cost=1e-3)
    for k in range(4):
        hand.set_target(fk(panda, ik.sample_configuration(panda, rng), "panda_hand"))
        q0 = ik.sample_configuration(panda, rng)
        for line_search in (True, False):
            compiled, python = both(
                panda, [[hand], [posture]], q0, seed=k, line_search=line_search, max_restarts=3
            )
            assert_same(compiled, python)


def test_unreachable_target_fails_alike_with_every_restart(panda):
    far = pin.SE3(np.eye(3), np.array([2.0, 0.0, 0.5]))  # beyond the arm's reach
    compiled, python = both(
        panda, [[tq.FrameTask("panda_hand", far)]], None, seed=1, max_iterations=60,
        max_restarts=4,
    )  # fmt: skip
    assert_same(compiled, python)
    assert not compiled.success and compiled.restarts == 4
    assert compiled.reason is ik.StopReason.STALLED
    assert within_limits(panda, compiled.q)


def test_iteration_budget_is_shared_by_restarts(panda):
    far = pin.SE3(np.eye(3), np.array([2.0, 0.0, 0.5]))
    compiled, python = both(
        panda, [[tq.FrameTask("panda_hand", far)]], None, seed=2, max_iterations=17
    )
    assert_same(compiled, python)
    assert compiled.iterations == 17 and compiled.reason is ik.StopReason.MAX_ITERATIONS


# ----------------------------------------------------------- planar, Talos, CoM
def test_planar_position_targets(planar):
    rng = np.random.default_rng(8)
    tip = planar.model.frames[-1].name
    task = tq.FrameTask(tip, orientation_cost=0.0)
    for k in range(6):
        goal = fk(planar, ik.sample_configuration(planar, rng), tip)
        task.set_target(goal)
        compiled, python = both(planar, [[task]], None, seed=k, tolerance=1e-6)
        assert_same(compiled, python)
        assert compiled.success
        reached = fk(planar, compiled.q, tip).translation
        assert np.linalg.norm(reached - goal.translation) <= 1e-6
        assert within_limits(planar, compiled.q)


def test_talos_hands_feet_and_com(talos):
    cfg = tq.Configuration(talos)
    soles = [tq.FrameTask(f, name=f) for f in ("left_sole_link", "right_sole_link")]
    for sole in soles:
        sole.set_target_from_configuration(cfg)
    start = cfg.get_transform_frame_to_world("gripper_left_base_link")
    com = tq.ComTask(cost=1.0, gain=1.0)
    hand = tq.FrameTask("gripper_left_base_link", orientation_cost=0.0, name="hand")
    posture = tq.PostureTask(cost=1e-2, gain=0.1)
    for k, offset in enumerate(([0.15, 0.05, 0.1], [0.1, -0.05, -0.15], [0.2, 0.1, 0.0])):
        target = pin.SE3(start.rotation, start.translation + np.array(offset))
        hand.set_target(target)
        com.set_target(cfg.get_com_in_world() + np.array([0.0, 0.0, -0.02]))
        compiled, python = both(
            talos, [[*soles, com], [hand], [posture]], None, levels=2, seed=k,
            restart_spread=0.2, max_iterations=80, max_restarts=3,
        )  # fmt: skip
        assert_same(compiled, python, q_tol=1e-8)
        if compiled.success:
            reached = fk(talos, compiled.q, hand.frame).translation
            assert np.linalg.norm(reached - target.translation) <= TOL[0]
            c = pin.centerOfMass(talos.model, talos.model.createData(), compiled.q)
            assert np.linalg.norm(c - com.target) <= TOL[0]
        assert within_limits(talos, compiled.q)


# ---------------------------------------------------------- what stays in Python
class _Hand(tq.FrameTask):
    """A subclass of a built-in task: its rows may differ, so Python fills them."""


def test_custom_tasks_constraints_and_samplers_use_the_python_loop(panda):
    rng = np.random.default_rng(4)
    target = fk(panda, ik.sample_configuration(panda, rng), "panda_hand")
    q0 = ik.sample_configuration(panda, rng)
    hand = tq.FrameTask("panda_hand", target)
    pull = PullTask("panda_link7", target.translation)
    custom_regulariser = PullTask("panda_link4", np.zeros(3))
    custom_regulariser.cost = 1e-4
    cases = {
        "custom goal": dict(stack=[[pull]]),
        "subclass goal": dict(stack=[[_Hand("panda_hand", target)]]),
        "custom task below": dict(stack=[[hand], [custom_regulariser]], levels=1),
        "hard constraint": dict(stack=[[hand]], constraints=[_Hand("panda_link0")]),
        "own sampler": dict(stack=[[hand]], sampler=lambda g: ik.sample_configuration(panda, g)),
    }
    cases["hard constraint"]["constraints"][0].set_target(fk(panda, q0, "panda_link0"))
    for name, case in cases.items():
        stack = case.pop("stack")
        res = ik.solve(panda, stack, q0, seed=0, max_iterations=40, **case)
        assert res.loop == "python", name
    assert ik.solve(panda, [[hand]], q0, seed=0).loop == "compiled"


def test_bad_loop_option(panda):
    with pytest.raises(InvalidInputError, match="loop"):
        ik.solve(panda, [[tq.FrameTask("panda_hand", pin.SE3.Identity())]], loop="c++")


# --------------------------------------------------------------------- threads
def test_threads_equal_one_worker_with_the_compiled_loop(panda):
    rng = np.random.default_rng(21)
    targets = [fk(panda, ik.sample_configuration(panda, rng), "panda_hand") for _ in range(12)]
    stack = [[tq.FrameTask("panda_hand")], [tq.PostureTask(cost=1e-3)]]
    one = ik.solve_batch(panda, stack, targets, q_init="random", seed=4, workers=1)
    threads = ik.solve_batch(
        panda, stack, targets, q_init="random", seed=4, workers=2, engine="threads",
        chunk_size=2,
    )  # fmt: skip
    assert {r.loop for r in one.flat()} == {"compiled"}
    assert {r.loop for r in threads.flat()} == {"compiled"}
    assert np.array_equal(one.q, threads.q)
    assert np.array_equal(one.iterations, threads.iterations)
    assert np.array_equal(one.success, threads.success) and one.success.all()
    for target, q in zip(targets, threads.q, strict=True):
        reached = target.actInv(fk(panda, q, "panda_hand"))
        assert np.linalg.norm(reached.translation) <= TOL[0]
        assert rotation_angle(reached.rotation) <= TOL[1]


@pytest.mark.parametrize("spread", [1.0, 0.3])
def test_restart_draws_are_the_default_samplers_draws_exactly(panda, spread):
    """The C++ loop's restarts, drawn at once, are those the Python loop draws one by one."""
    from taskqp.ik.kernel_loop import restart_draws

    joints = ik.sampling.bounded_joints(panda)
    for seed in range(200):
        q_ref = ik.sample_configuration(panda, np.random.default_rng(10**6 + seed))
        at_once = restart_draws(np.random.default_rng(seed), q_ref, joints, spread, 5)
        rng = np.random.default_rng(seed)
        one_by_one = [ik.sample_configuration(panda, rng, q_ref, spread) for _ in range(5)]
        assert np.array_equal(at_once, np.array(one_by_one))
        # and both are NumPy's uniform draws within the limits
        iq, lo, hi = joints
        u = np.random.default_rng(seed).uniform(lo, hi, size=(5, iq.size))
        expected = np.tile(q_ref, (5, 1))
        expected[:, iq] = u if spread == 1.0 else expected[:, iq] + spread * (u - expected[:, iq])
        assert np.array_equal(at_once, expected)


@pytest.mark.parametrize(
    "make_seed",
    [lambda: 5, lambda: np.random.SeedSequence(5), lambda: np.random.default_rng(5)],
    ids=["int", "SeedSequence", "Generator"],
)
def test_a_loop_that_gives_up_leaves_the_solve_to_the_python_loop(panda, monkeypatch, make_seed):
    """The C++ loop gives up on a step the formulation would hand to its fallback: the
    Python loop then solves from the start, with the seeded restarts untouched (a
    Generator given as the seed put back as it was)."""
    from taskqp.formulations.compiled import _Compiled

    bound = _Compiled.step_for_loop
    calls = []

    class _GivesUp:
        def __init__(self, step):
            self.step = step

        def ik(self, *args):
            calls.append(args)
            return (False, None, 0, 0, 0, False, None)

        ik_seeded = ik

    monkeypatch.setattr(
        _Compiled, "step_for_loop", lambda self, cfg, dt: _GivesUp(bound(self, cfg, dt))
    )
    far = pin.SE3(np.eye(3), np.array([2.0, 0.0, 0.5]))  # restarts every time
    task = tq.FrameTask("panda_hand", far)
    options = {"max_iterations": 40, "max_restarts": 3}
    given_up = ik.solve(panda, [[task]], None, seed=make_seed(), **options)
    monkeypatch.undo()
    python = ik.solve(panda, [[task]], None, seed=make_seed(), loop="python", **options)
    assert calls and given_up.loop == "python"
    assert given_up.restarts == python.restarts == 3
    assert np.array_equal(given_up.q, python.q) and given_up.iterations == python.iterations
