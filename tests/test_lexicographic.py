"""Lexicographic QP: equals the closed-form recursion when nothing is active,
is optimal level by level against an independent full-space cascade when
limits are active, and keeps strict priority where the weighted sum does not."""

from __future__ import annotations

import numpy as np
import pytest
from _backends import EXACT, FIRST_ORDER
from _reference import lexicographic_reference
from hypothesis import given
from hypothesis import strategies as st

import taskqp as tq
from taskqp.exceptions import InfeasibleError

ALL = EXACT + FIRST_ORDER


def _tol(solver: str) -> float:
    return 1e-8 if solver in EXACT else 1e-5


def random_stack(seed: int, nv: int, sizes: list[int], rank_drop: bool = False):
    rng = np.random.default_rng(seed)
    levels = []
    for k, m in enumerate(sizes):
        A = rng.standard_normal((m, nv))
        if rank_drop and m > 1 and k == 0:
            A[-1] = A[0] * 2.0  # a rank-deficient level
        b = rng.standard_normal(m)
        cost = rng.uniform(0.5, 2.0, size=m)
        levels.append([tq.LinearTask(A, b, cost=cost, name=f"L{k + 1}")])
    return tq.Stack(levels)


@given(
    seed=st.integers(0, 10_000),
    nv=st.integers(3, 12),
    sizes=st.lists(st.integers(1, 5), min_size=1, max_size=5),
    rank_drop=st.booleans(),
)
def test_equals_recursion_on_random_stacks(seed, nv, sizes, rank_drop):
    stack = random_stack(seed, nv, sizes, rank_drop)
    q = np.zeros(nv)
    ref = tq.solve(stack, q, 0.01, method="nullspace")
    for solver in EXACT:
        v = tq.solve(stack, q, 0.01, method="lexicographic", solver=solver, fast_path=False)
        np.testing.assert_allclose(v, ref, atol=1e-8 * (1 + np.abs(ref).max()))


@pytest.mark.parametrize("solver", ALL)
def test_equals_recursion_every_backend(solver):
    stack = random_stack(3, 9, [3, 2, 4, 2], rank_drop=True)
    ref = tq.solve(stack, np.zeros(9), 0.01, method="nullspace")
    v = tq.solve(stack, np.zeros(9), 0.01, method="lexicographic", solver=solver, fast_path=False)
    np.testing.assert_allclose(v, ref, atol=_tol(solver) * (1 + np.abs(ref).max()))


def test_fast_path_equals_backend_path():
    stack = random_stack(7, 8, [2, 3, 3])
    a = tq.solve(stack, np.zeros(8), 0.01, method="lexicographic", solver="daqp")
    b = tq.solve(stack, np.zeros(8), 0.01, method="lexicographic", solver="daqp", fast_path=False)
    np.testing.assert_allclose(a, b, atol=1e-10)


def test_seed_law_is_two_level_hierarchy():
    """v = J⁺ẋ − α N ∇H equals the lexicographic QP with level 2 'v ≈ −α∇H'."""
    rng = np.random.default_rng(11)
    J = rng.standard_normal((3, 7))
    xdot = rng.standard_normal(3)
    theta = rng.uniform(-1, 1, 7)
    lo, hi = -1.5 * np.ones(7), 1.5 * np.ones(7)
    alpha = 0.2
    cost = tq.JointLimitCost(lo, hi)
    grad = 2.0 / (hi - lo) ** 2 * (theta - 0.5 * (lo + hi))
    Jp = np.linalg.pinv(J)
    seed_v = Jp @ xdot - alpha * (np.eye(7) - Jp @ J) @ grad
    stack = tq.Stack([[tq.LinearTask(J, xdot)], [tq.GradientTask([(1.0, cost)], alpha)]])
    for solver in EXACT:
        v = tq.solve(stack, theta, 0.01, method="lexicographic", solver=solver, fast_path=False)
        np.testing.assert_allclose(v, seed_v, atol=1e-10)


@pytest.mark.parametrize("solver", ALL)
def test_active_limits_hold_and_levels_optimal(solver):
    rng = np.random.default_rng(5)
    nv = 8
    stack = random_stack(21, nv, [2, 3, 4])
    v_max = rng.uniform(0.05, 0.3, nv)
    limits = [tq.VelocityLimit(v_max=v_max)]
    v = tq.solve(
        stack,
        np.zeros(nv),
        0.01,
        method="lexicographic",
        solver=solver,
        limits=limits,
        fast_path=False,
    )
    tol = _tol(solver)
    assert np.all(np.abs(v) <= v_max + tol)
    assert np.any(np.isclose(np.abs(v), v_max, atol=1e-6)), "test meant a limit to be active"
    levels = []
    for level in stack:
        rows = level.tasks[0].compute_rows(tq.JointSpaceConfiguration(np.zeros(nv)), 0.01)
        levels.append(("eq", rows.A * rows.cost[:, None], rows.b * rows.cost))
    _, values = lexicographic_reference(levels, nv, -v_max, v_max)
    for (_, A, b), best in zip(levels, values, strict=True):
        # strictly prioritised residuals match the independent cascade, level by level
        assert np.linalg.norm(A @ v - b) == pytest.approx(best, abs=max(1e-6, 100 * tol))


def test_backends_agree_on_residuals_with_limits_active():
    nv = 10
    stack = random_stack(8, nv, [3, 3, 5])
    limits = [tq.VelocityLimit(v_max=np.full(nv, 0.15))]
    res = {}
    for solver in ALL:
        s = tq.Solver(stack, method="lexicographic", solver=solver, limits=limits)
        s.solve(np.zeros(nv), 0.01)
        res[solver] = [lv.residual for lv in s.last_result.levels]
    for solver in ALL:
        np.testing.assert_allclose(
            res[solver], res["daqp"], atol=1e-4 if solver in FIRST_ORDER else 1e-8
        )


def test_strict_priority_against_weighted():
    """A conflicting lower level never degrades the higher one; the weighted sum does."""
    nv = 4
    A1 = np.array([[1.0, 1.0, 0.0, 0.0]])
    A2 = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])
    high = tq.LinearTask(A1, [1.0], name="high")
    low = tq.LinearTask(A2, [-3.0, -3.0], cost=10.0, name="low")  # wants A1 v = -6
    stack = tq.Stack([[high], [low]])
    limits = [tq.VelocityLimit(v_max=np.full(nv, 2.0))]
    v_lex = tq.solve(stack, np.zeros(nv), 0.01, method="lexicographic", limits=limits)
    v_w = tq.solve(stack, np.zeros(nv), 0.01, method="weighted", limits=limits)
    assert A1 @ v_lex == pytest.approx([1.0], abs=1e-9)
    assert abs(float((A1 @ v_w)[0]) - 1.0) > 0.5


def test_inequality_level_keeps_its_slack():
    nv = 5
    rng = np.random.default_rng(2)
    C = rng.standard_normal((2, nv))
    box = tq.LinearInequalityTask(C, lower=[-0.1, 0.2], upper=[0.1, 0.4], name="box")
    A2 = rng.standard_normal((3, nv))
    b2 = 3 * rng.standard_normal(3)
    task = tq.LinearTask(A2, b2, name="track")
    limits = [tq.VelocityLimit(v_max=np.full(nv, 0.5))]
    stack = tq.Stack([[box], [task]])
    v = tq.solve(stack, np.zeros(nv), 0.01, method="lexicographic", limits=limits)
    _, values = lexicographic_reference(
        [("ineq", C, box.lower, box.upper), ("eq", A2, b2)],
        nv,
        -0.5 * np.ones(nv),
        0.5 * np.ones(nv),
    )
    Cv = C @ v
    assert np.all(Cv >= box.lower - 1e-8) and np.all(Cv <= box.upper + 1e-8)
    assert np.linalg.norm(A2 @ v - b2) == pytest.approx(values[1], abs=1e-6)


def test_infeasible_constraints_are_named():
    nv = 3
    c1 = tq.LinearTask(np.array([[1.0, 0, 0]]), [1.0], name="left_contact")
    c2 = tq.LinearTask(np.array([[1.0, 0, 0]]), [-1.0], name="right_contact")
    stack = tq.Stack([[tq.LinearTask(np.eye(3), np.zeros(3))]])
    with pytest.raises(InfeasibleError) as info:
        tq.solve(stack, np.zeros(nv), 0.01, method="lexicographic", constraints=[c1, c2])
    assert "left_contact" in str(info.value) and "right_contact" in str(info.value)
    assert info.value.conflicting


def test_constraint_against_limits_is_named_and_can_be_softened():
    nv = 3
    c1 = tq.LinearTask(np.array([[1.0, 0, 0]]), [5.0], name="reach_far")
    stack = tq.Stack([[tq.LinearTask(np.eye(3), np.zeros(3))]])
    limits = [tq.VelocityLimit(v_max=np.ones(nv))]
    with pytest.raises(InfeasibleError, match="reach_far"):
        tq.solve(stack, np.zeros(nv), 0.01, limits=limits, constraints=[c1])
    v = tq.solve(stack, np.zeros(nv), 0.01, limits=limits, constraints=[c1], on_infeasible="soften")
    assert v[0] == pytest.approx(1.0, abs=1e-8)  # as close as the limit allows


def test_hard_constraint_held_exactly_with_limits():
    rng = np.random.default_rng(9)
    nv = 7
    E = rng.standard_normal((2, nv))
    cons = tq.LinearTask(E, [0.05, -0.02], name="contact")
    stack = random_stack(4, nv, [3, 4])
    limits = [tq.VelocityLimit(v_max=np.full(nv, 0.2))]
    for solver in ALL:
        v = tq.solve(stack, np.zeros(nv), 0.01, solver=solver, limits=limits, constraints=[cons])
        np.testing.assert_allclose(E @ v, [0.05, -0.02], atol=10 * _tol(solver))
        assert np.all(np.abs(v) <= 0.2 + _tol(solver))


def test_solver_object_warm_start_matches_fresh_solve():
    nv = 9
    stack = random_stack(12, nv, [3, 4])
    limits = [tq.VelocityLimit(v_max=np.full(nv, 0.2))]
    for solver in ALL:
        s = tq.Solver(stack, method="lexicographic", solver=solver, limits=limits, fast_path=False)
        q = np.zeros(nv)
        for _ in range(5):
            v = s.solve(q, 0.01)
            fresh = tq.solve(stack, q, 0.01, solver=solver, limits=limits, fast_path=False)
            np.testing.assert_allclose(v, fresh, atol=100 * _tol(solver))
            q = q + 0.01 * v


def test_native_daqp_hierarchy_matches_cascade_with_limits():
    """DAQP's hierarchical mode (one call) against the null-space cascade."""
    nv = 9
    limits = [tq.VelocityLimit(v_max=np.full(nv, 0.2))]
    for seed in range(4):
        stack = random_stack(100 + seed, nv, [3, 2, 4])
        cascade = tq.solve(stack, np.zeros(nv), 0.01, solver="daqp", limits=limits)
        native = tq.Solver(stack, solver="daqp", limits=limits, native_hierarchy=True)
        v = native.solve(np.zeros(nv), 0.01)
        np.testing.assert_allclose(v, cascade, atol=1e-6)
        assert np.all(np.abs(v) <= 0.2 + 1e-6)
        assert native.last_result.backend.startswith("daqp")


def test_native_hierarchy_refuses_other_backends():
    with pytest.raises(tq.exceptions.UnsupportedError, match="daqp"):
        tq.Solver(random_stack(1, 4, [2]), solver="quadprog", native_hierarchy=True)


def test_damped_hierarchy_equals_damped_closed_form():
    stack = random_stack(31, 8, [3, 3, 2])
    q = np.zeros(8)
    for lam in (0.05, 0.5):
        ref = tq.solve(stack, q, 0.01, method="nullspace", damping=lam)
        undamped = tq.solve(stack, q, 0.01, method="nullspace")
        v = tq.solve(stack, q, 0.01, solver="daqp", damping=lam, fast_path=False)
        np.testing.assert_allclose(v, ref, atol=1e-8)
        assert np.linalg.norm(v) < np.linalg.norm(undamped)


def test_solver_reset_starts_acceleration_limit_from_rest():
    """reset() forgets the previous velocity: the next step is bounded by a_max dt from zero."""
    stack = tq.Stack([[tq.LinearTask(np.eye(2), [1.0, 1.0])]])
    limit = tq.AccelerationLimit(np.full(2, 10.0))
    solver = tq.Solver(stack, limits=[limit])
    v = np.zeros(2)
    for _ in range(5):
        v = solver.solve(np.zeros(2), 0.01)
    assert np.allclose(v, 0.5)  # 5 steps of 10 rad/s² × 10 ms
    solver.reset()
    np.testing.assert_allclose(solver.solve(np.zeros(2), 0.01), 0.1, atol=1e-9)


@pytest.mark.parametrize("method", ["lexicographic", "weighted"])
def test_level_residuals_describe_the_returned_velocity(method):
    """Residuals are worked out when read; changing the returned v in place must not alter them."""
    rng = np.random.default_rng(5)
    nv = 6
    tasks = [
        tq.LinearTask(rng.standard_normal((3, nv)), rng.standard_normal(3)),
        tq.LinearTask(rng.standard_normal((4, nv)), rng.standard_normal(4)),
    ]
    solver = tq.Solver(tq.Stack([[tasks[0]], [tasks[1]]]), method=method)
    v = solver.solve(np.zeros(nv), 0.01)
    expected = [float(np.linalg.norm(t.A @ v - t.b)) for t in tasks]
    v *= 0.0  # the caller's array, e.g. scaled in place before sending it to the robot
    got = [level.residual for level in solver.last_result.levels]
    np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-12)
    assert got[1] > 1e-3  # the lower level cannot be met exactly: the test has teeth
