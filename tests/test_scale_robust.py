"""Badly scaled stacks: right answers, never a false infeasibility.

The cases (``tests/_scale_cases.py``) are what a user might write: random
LinearTask / LinearInequalityTask levels whose rows are scaled one by one by up
to 1e±9, zero and duplicated rows, rank-1 levels, free and one-sided bounds, hard
rows that keep ``v = 0`` and a velocity box of 1e-9 to 1e3. Each is solved by
both methods on the compiled kernel and on the Python formulations with DAQP,
and checked without the code under test: the box to 1e-9 of each side, the hard
rows per unit row norm, each level (or the weighted objective, as one level with
the damping's rows) against an independent quadprog optimum on the rows divided
by their norms.

``v = 0`` keeps every hard row and the box, so no solve may raise. Seeded: the
same cases every run. ``python benchmarks/scale_robust.py`` counts the same
checks over more cases and spreads (benchmarks/results/scale_robust.md).
"""

from __future__ import annotations

import numpy as np
import pytest
from _scale_cases import DT, run_case, scaled_case

import taskqp as tq
from taskqp.exceptions import InfeasibleError

PATHS = [
    ("lexicographic", None),
    ("lexicographic", "daqp"),
    ("weighted", None),
    ("weighted", "daqp"),
]
#: Cases per spread (seeds 0..N-1): the 1e±9 ones failed 10 % (lexicographic) to 37 %
#: (weighted on DAQP) of their solves before the rows were equilibrated.
CASES = {3.0: 12, 9.0: 40}
#: Solves left unsolved but reported so (see the test): seed 15 at 1e±9, where DAQP,
#: the kernel's dense QP and quadprog all fail on the weighted QP in both forms, is
#: solved only by the kernel's QR-factored weighted QP, which the Python path calls
#: after DAQP (0 measured with the kernel built; 1 where it is not).
REPORTED_UNSOLVED = {(9.0, "weighted", "daqp"): 1}


@pytest.mark.parametrize(("method", "solver"), PATHS)
@pytest.mark.parametrize("spread", sorted(CASES))
def test_badly_scaled_stacks_are_solved_right(spread: float, method: str, solver: str | None):
    failures, reported = [], []
    unsolved_references = 0
    for seed in range(CASES[spread]):
        out = run_case(scaled_case(seed, spread), method, solver)
        unsolved_references += out.unsolved_references
        if out.kind == "reported unsolved":
            reported.append(f"seed {seed}: {out.detail}")
        elif out.kind != "ok":
            failures.append(f"seed {seed}: {out.kind}: {out.detail}")
    assert not failures, f"{len(failures)} of {CASES[spread]} wrong:\n" + "\n".join(failures)
    # No solver found the answer, last_result says so, and v keeps every limit and hard
    # row: honest, but not right. Only the Python weighted QP on DAQP has such a case here.
    assert len(reported) <= REPORTED_UNSOLVED.get((spread, method, solver), 0), reported
    # The reference must itself have judged nearly every level (else the test says little).
    assert unsolved_references <= max(1, CASES[spread] // 20)


def _solver(rows, method, constraints, v_max=1.0, **kwargs):
    nv = rows[0].A.shape[1]
    return tq.Solver(
        tq.Stack([[r] for r in rows]),
        method=method,
        limits=[tq.VelocityLimit(v_max=np.full(nv, v_max))],
        constraints=constraints,
        **kwargs,
    )


@pytest.mark.parametrize("method", ["lexicographic", "weighted"])
@pytest.mark.parametrize("solver", [None, "daqp"])
def test_zero_hard_row_that_excludes_zero_is_infeasible(method, solver):
    # 0 · v ≥ 1 holds for no velocity: a real conflict, reported as one.
    nv = 3
    goal = tq.LinearTask(np.eye(nv), np.ones(nv), name="goal")
    bad = tq.LinearInequalityTask(np.zeros((1, nv)), lower=1.0, name="zero_row")
    with pytest.raises(InfeasibleError):
        _solver([goal], method, [bad], solver=solver).solve(np.zeros(nv), DT)


@pytest.mark.parametrize("method", ["lexicographic", "weighted"])
@pytest.mark.parametrize("solver", [None, "daqp"])
def test_zero_hard_equality_with_target_is_infeasible(method, solver):
    nv = 3
    goal = tq.LinearTask(np.eye(nv), np.ones(nv), name="goal")
    bad = tq.LinearTask(np.zeros((1, nv)), np.array([1e-6]), name="zero_eq")
    with pytest.raises(InfeasibleError):
        _solver([goal], method, [bad], solver=solver).solve(np.zeros(nv), DT)


@pytest.mark.parametrize("method", ["lexicographic", "weighted"])
@pytest.mark.parametrize("solver", [None, "daqp"])
def test_zero_row_with_a_target_is_an_unreachable_objective(method, solver):
    # A zero objective row asking for 5 and a zero inequality row asking for ≥ 2: no
    # velocity reaches them, which is their residual and slack, not an infeasibility.
    nv = 3
    reach = tq.LinearTask(
        np.vstack([np.zeros(nv), np.eye(nv)[0]]), np.array([5.0, 0.3]), name="reach"
    )
    push = tq.LinearInequalityTask(np.zeros((1, nv)), lower=2.0, name="push")
    rest = tq.LinearTask(np.eye(nv), np.zeros(nv), name="rest")
    s = _solver([reach, push, rest], method, None, solver=solver)
    v = s.solve(np.zeros(nv), DT)
    expected = np.array([0.3, 0.0, 0.0]) if method == "lexicographic" else None
    if expected is not None:
        np.testing.assert_allclose(v, expected, atol=1e-9)
    else:  # weighted: 0.3 for v[0] traded against "rest" with equal weights
        np.testing.assert_allclose(v, [0.15, 0.0, 0.0], atol=1e-7)
    levels = s.last_result.levels
    assert not any(getattr(r, "unsolved", False) for r in levels)


@pytest.mark.parametrize("solver", [None, "daqp"])
def test_scaling_a_constraint_row_changes_nothing(solver):
    # The same hard row written at 1e-9, 1 and 1e9 (sides scaled with it) gives the same v.
    rng = np.random.default_rng(3)
    nv = 5
    A = rng.standard_normal((3, nv))
    goal = tq.LinearTask(A, rng.standard_normal(3), name="goal")
    row = rng.standard_normal((1, nv))
    answers = []
    for scale in (1e-9, 1.0, 1e9):
        hard = tq.LinearInequalityTask(row * scale, lower=-0.05 * scale, upper=0.05 * scale)
        answers.append(
            _solver([goal], "lexicographic", [hard], solver=solver).solve(np.zeros(nv), DT)
        )
    assert abs(float((row @ answers[1])[0])) == pytest.approx(0.05, abs=1e-9)  # the row binds
    np.testing.assert_allclose(answers[0], answers[1], rtol=0, atol=1e-9)
    np.testing.assert_allclose(answers[2], answers[1], rtol=0, atol=1e-9)


def _always_failing(monkeypatch):
    """Every Python backend's solve raises, as on a QP no solver can handle."""
    from taskqp.backends.backend import Backend
    from taskqp.exceptions import SolverError

    def fail(self, qp, slot=0, level=None, trusted=False):
        raise SolverError(f"{self.name}: made to fail", backend=self.name, status="made to fail")

    monkeypatch.setattr(Backend, "solve", fail)


def test_no_backend_solving_a_level_keeps_the_answer_above_and_says_so(monkeypatch):
    # Level 1 asks v = (2, 2, 2) within |v| ≤ 1: a QP. With every backend failing, the
    # level keeps v* = 0 (nothing above it), which keeps the box, instead of raising.
    nv = 3
    first = tq.LinearTask(np.eye(nv), np.full(nv, 2.0), name="far")
    second = tq.LinearTask(np.eye(nv)[:1], [0.5], name="second")
    s = _solver([first, second], "lexicographic", None, solver="daqp")
    _always_failing(monkeypatch)
    v = s.solve(np.zeros(nv), DT)
    np.testing.assert_array_equal(v, np.zeros(nv))
    reports = s.last_result.levels
    assert reports[0].unsolved and reports[0].used_qp
    assert "no backend solved its QP" in s.last_result.fallback
    assert "unsolved" in s.last_result.summary()


def test_no_backend_and_a_hard_row_broken_at_the_known_point_still_raises(monkeypatch):
    # A hard row that v = 0 breaks (v[0] ≥ 0.5) while the box allows it: keeping v = 0
    # would read as a conflict no solve established, so the backend's failure is raised
    # as itself (not as an InfeasibleError).
    from taskqp.exceptions import SolverError

    nv = 3
    goal = tq.LinearTask(np.eye(nv), np.full(nv, 2.0), name="far")
    hard = tq.LinearInequalityTask(np.eye(nv)[:1], lower=0.5, name="push")
    s = _solver([goal], "lexicographic", [hard], solver="daqp")
    _always_failing(monkeypatch)
    with pytest.raises(SolverError) as info:
        s.solve(np.zeros(nv), DT)
    assert not isinstance(info.value, InfeasibleError)
    assert "made to fail" in str(info.value)


def test_no_backend_solving_a_badly_scaled_weighted_qp_returns_zero_and_says_so(monkeypatch):
    # Rows of 1e9 beside 1e-9 (the case where the weighted fallbacks apply), every Python
    # backend failing and the kernel's QP out of reach: v = 0 keeps the box, reported.
    import taskqp.formulations.weighted as weighted

    nv = 3
    rows = np.diag([1e9, 1.0, 1e-9])
    goal = tq.LinearTask(rows, rows @ np.full(nv, 2.0), name="far")
    s = _solver([goal], "weighted", None, solver="daqp")
    _always_failing(monkeypatch)
    monkeypatch.setattr(weighted.WeightedQP, "_on_kernel", lambda self, layout, hard: None)
    v = s.solve(np.zeros(nv), DT)
    np.testing.assert_array_equal(v, np.zeros(nv))
    assert all(r.unsolved for r in s.last_result.levels)
    assert "v = 0" in s.last_result.fallback
