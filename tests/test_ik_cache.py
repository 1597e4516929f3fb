"""ik.solve keeps its setup between calls (taskqp.ik.cache): invisible in the results.

Every cached solve is compared with the same solve on a setup built for it alone
(``_cache=SolveCache(0)`` keeps nothing), field by field and bit for bit, through
target changes, task changes that alter the step's structure, option changes and an
edited model; the cache's hit count shows the kept setup was the one used.
"""

from __future__ import annotations

import threading

import numpy as np
import pinocchio as pin
import pytest
from _fk_checks import fk

import taskqp as tq
from taskqp import ik
from taskqp.ik.cache import SOLVES, SolveCache, solve_key
from taskqp.kernel import step as step_kernel

TOL = (1e-4, 1e-3)
HAND = "panda_hand"


def cases(robot: tq.Robot, n: int, seed: int) -> list[tuple[pin.SE3, np.ndarray]]:
    """``n`` reachable hand poses (FK of random q) and random starts."""
    rng = np.random.default_rng(seed)
    return [
        (fk(robot, ik.sample_configuration(robot, rng), HAND), ik.sample_configuration(robot, rng))
        for _ in range(n)
    ]


def assert_identical(a: ik.IKResult, b: ik.IKResult) -> None:
    assert np.array_equal(a.q, b.q)
    assert (a.success, a.reason, a.iterations, a.restarts, a.loop) == (
        b.success, b.reason, b.iterations, b.restarts, b.loop,
    )  # fmt: skip
    assert a.errors == b.errors  # names, quantities, units, levels and values, exactly
    assert a.message == b.message


def fresh(*args, **kwargs) -> ik.IKResult:
    """The solve on a setup of its own (nothing kept, nothing reused)."""
    return ik.solve(*args, _cache=SolveCache(0), **kwargs)


@pytest.fixture
def cache():
    SOLVES.clear()
    yield SOLVES
    SOLVES.clear()


@pytest.mark.parametrize("loop", ["auto", "python"])
def test_a_loop_of_solves_reuses_its_setup_and_matches_fresh_solves(panda, cache, loop):
    task = tq.FrameTask(HAND)
    hits = cache.hits
    for k, (target, q0) in enumerate(cases(panda, 6, 40)):
        task.set_target(target)  # the user's loop: a new target, the same task
        kept = ik.solve(panda, [[task]], q0, seed=k, loop=loop, tolerance=TOL)
        assert_identical(kept, fresh(panda, [[task]], q0, seed=k, loop=loop, tolerance=TOL))
    assert cache.hits - hits == 5  # every solve after the first found the setup
    assert len(cache) == 1


def test_a_target_changed_in_place_is_read_again(panda, cache):
    task = tq.FrameTask(HAND)
    (t1, q0), (t2, _) = cases(panda, 2, 41)
    task.set_target(t1)
    ik.solve(panda, [[task]], q0, seed=0)
    task.target.translation = t2.translation  # edited, not replaced
    task.target.rotation = t2.rotation
    kept = ik.solve(panda, [[task]], q0, seed=0)
    assert cache.hits >= 1
    assert_identical(kept, fresh(panda, [[task]], q0, seed=0))
    reached = t2.actInv(fk(panda, kept.q, HAND))
    assert kept.success and np.linalg.norm(reached.translation) <= TOL[0]


def test_changes_of_a_tasks_structure_give_fresh_results(panda, cache):
    """Costs that drop axes, a damping that moves the rows to Python, another frame, a
    new level: each solve equals a fresh one (no stale layout, goals or step)."""
    task = tq.FrameTask(HAND)
    posture = tq.PostureTask(cost=1e-3)
    posture.set_target(panda.q0)
    steps = [
        lambda: None,
        lambda: task.set_position_cost([1.0, 1.0, 0.0]),  # an axis dropped
        lambda: task.set_orientation_cost(0.0),  # position only
        lambda: setattr(task, "lm_damping", 1e-3),  # damped: Python's rows
        lambda: setattr(task, "lm_damping", 0.0),
        lambda: setattr(task, "frame", "panda_link7"),  # another frame
    ]
    for k, (change, (target, q0)) in enumerate(zip(steps, cases(panda, 6, 42), strict=True)):
        change()
        task.set_target(target)
        for stack in ([[task]], [[task], [posture]]):
            kept = ik.solve(panda, stack, q0, seed=k, tolerance=TOL)
            assert_identical(kept, fresh(panda, stack, q0, seed=k, tolerance=TOL))
    # the damped solve ran in Python, the others in C++: the changes reached the loop
    assert cache.misses >= 2 * 3


def test_other_options_are_other_setups(panda, cache):
    task = tq.FrameTask(HAND)
    ((target, q0),) = cases(panda, 1, 43)
    task.set_target(target)
    for options in (
        {}, {"max_step": 0.2}, {"method": "weighted"}, {"max_iterations": 3},
        {"tolerance": 1e-2}, {"max_step": 0.2},
    ):  # fmt: skip
        kept = ik.solve(panda, [[task]], q0, seed=1, **options)
        assert_identical(kept, fresh(panda, [[task]], q0, seed=1, **options))
    assert len(cache) == 5 and cache.hits == 1  # only the repeated max_step=0.2


def test_an_edited_joint_limit_is_not_served_stale(cache):
    robot = tq.Robot.from_example("panda")  # its own model: edited here
    task = tq.FrameTask(HAND)
    ((target, q0),) = cases(robot, 1, 44)
    task.set_target(target)
    ik.solve(robot, [[task]], q0, seed=2)
    robot.model.upperPositionLimit[0] = 0.5 * robot.model.upperPositionLimit[0]
    before = cache.hits
    kept = ik.solve(robot, [[task]], q0, seed=2)
    assert cache.hits == before + 1 and len(cache) == 1  # found, refused, rebuilt
    assert_identical(kept, fresh(robot, [[task]], q0, seed=2))


def test_keys_name_structure_not_data(panda):
    task = tq.FrameTask(HAND)
    other = tq.FrameTask(HAND)

    def key(stack, settings=(1.0,), options=None):
        return solve_key(panda, stack, None, None, settings, options or {})

    first = key([[task]])
    task.set_target(pin.SE3.Random())
    task.gain = 0.5
    assert key([[task]]) == first  # data only
    assert key([[other]]) != first  # another task
    assert key([task]) != first  # another spelling of the stack (another setup)
    assert key([[task]], (1,)) != first  # an int is not a float
    task.lm_damping = 1e-3
    assert key([[task]]) != first
    assert key([[task]], options={"x": object()}) is None  # not keyable: no cache
    assert key([[task]], options={"x": np.zeros(10**5)}) is None
    assert key([[task]], options={"x": {"a": [1.0]}}) is not None
    limit = tq.VelocityLimit(v_max=np.full(7, 1.0))
    with_limit = solve_key(panda, [[task]], None, [limit], (1.0,), {})
    limit.v_max[0] = 0.5  # edited in place
    assert solve_key(panda, [[task]], None, [limit], (1.0,), {}) != with_limit


def test_a_setup_serves_one_solve_at_a_time(panda, cache):
    """A thread solving while another holds the setup builds its own."""
    task = tq.FrameTask(HAND)
    ((_, q0),) = cases(panda, 1, 45)
    task.set_target(pin.SE3(np.eye(3), np.array([5.0, 0.0, 0.0])))  # unreachable: restarts
    inside = threading.Event()
    go_on = threading.Event()

    def sampler(rng):  # runs inside the first solve (the Python loop calls it)
        inside.set()
        go_on.wait(10)
        return ik.sample_configuration(panda, rng)

    key_options = {"max_iterations": 30, "stall_iterations": 1, "loop": "python"}
    results = {}
    first = threading.Thread(
        target=lambda: results.setdefault(
            "a", ik.solve(panda, [[task]], q0, seed=3, sampler=sampler, **key_options)
        )
    )
    first.start()
    assert inside.wait(10)
    results["b"] = ik.solve(panda, [[task]], q0, seed=3, **key_options)  # the setup is out
    go_on.set()
    first.join(10)
    assert cache.misses == 2 and cache.hits == 0
    assert_identical(results["b"], fresh(panda, [[task]], q0, seed=3, **key_options))


@pytest.mark.skipif(not step_kernel.available(), reason="no one-call step")
def test_the_batch_setup_equals_fresh_solves(panda):
    """solve_batch keeps one setup per worker's share; each solve must not see the last."""
    pairs = cases(panda, 6, 30)
    targets = [t for t, _ in pairs]
    starts = np.array([q for _, q in pairs])
    batch = ik.solve_batch(panda, [[tq.FrameTask(HAND)]], targets, q_init=starts, seed=7)
    seeds = np.random.SeedSequence(7)
    for i, (res, (target, q0)) in enumerate(zip(batch, pairs, strict=True)):
        task = tq.FrameTask(HAND)
        task.set_target(target)
        unit = np.random.SeedSequence(seeds.entropy, spawn_key=(i,))
        seed = np.random.SeedSequence(unit.entropy, spawn_key=(*unit.spawn_key, 1))
        assert_identical(res, fresh(panda, [[task]], q0, seed=seed))
