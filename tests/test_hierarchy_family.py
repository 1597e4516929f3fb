"""Level optimality on mixed strict hierarchies, on every installed backend and DAQP's native mode.

The family (tests/_hierarchy_family.py) mixes full-rank and rank-2 inconsistent
equality levels, levels of two weighted tasks and inequality levels, under hard
equalities and inequalities and a binding velocity box; every problem is
feasible. Each solve is checked against tests/_kernel_cases.py's independent
reference: per level, one full-space QP with the levels above held at the
values the solve reached (no null-space bases, no truncation, no cascade).

Examples per backend: 500 with ``HYPOTHESIS_PROFILE=dev``, a bounded and
derandomized share in CI.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from _backends import KERNEL
from _hierarchy_family import mixed_problem
from _kernel_cases import DT, assert_level_optimal, gather, well_separated
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import taskqp as tq
from taskqp.backends import Backend, available_solvers, get_backend
from taskqp.exceptions import SolverError, UnsupportedError
from taskqp.formulations.lexicographic_daqp import NATIVE_TOLERANCE
from taskqp.linalg import DEFAULT_EPS

PROFILE = os.environ.get("HYPOTHESIS_PROFILE", "ci")
#: Examples per backend: what the family must pass (dev) and CI's bounded share.
EXAMPLES = {"dev": 500, "ci": 25}.get(PROFILE, 100)
family = settings(max_examples=EXAMPLES, derandomize=PROFILE == "ci", deadline=None)
seeds = st.integers(0, 2**32 - 1)

#: Every installed backend the cascade can run on; "kernel" is the compiled path.
BACKENDS = KERNEL + [name for name in available_solvers() if name != "kernel"]


def _tolerances(name: str) -> tuple[float, float]:
    """(hard-row tolerance, level rtol) a backend's answers are held to.

    Exact (active-set) backends: 1e-8 and 1e-6. First-order and interior-point
    backends stop at a KKT tolerance; on this family's worst-conditioned levels
    (multipliers up to 1e6) that leaves a level up to 1.5e-4 of its scale above
    its optimum (piqp, benchmarks/hierarchy_family.py), so they are held to 1e-3.
    """
    backend = get_backend(name)
    if backend.exact:
        return 1e-8, 1e-6
    return max(1e-8, 10 * backend.tolerance), 1e-3


def _checked(problem, eps: float = DEFAULT_EPS):
    g = gather(problem.stack, problem.constraints, problem.limits, problem.q, DT)
    # The cascade truncates σ at eps, the reference does not: compare where that is moot.
    assume(well_separated(g, eps))
    return g


@pytest.mark.parametrize("name", BACKENDS)
@family
@given(seed=seeds)
def test_every_backend_is_level_optimal_on_mixed_hierarchies(name: str, seed: int) -> None:
    problem = mixed_problem(seed)
    g = _checked(problem)
    solver = tq.Solver(
        problem.stack,
        method="lexicographic",
        solver=name,
        limits=problem.limits,
        constraints=problem.constraints,
    )
    v = solver.solve(problem.q, DT)  # a feasible problem: no exception is acceptable
    hard_tol, rtol = _tolerances(name)
    assert np.all(np.isfinite(v))
    assert_level_optimal(g, v, rtol, f"{name}, {problem.describe()}", hard_tol=hard_tol)


#: DAQP regularises each level's slack problem (see lexicographic_daqp): its optimum is
#: accurate to about ten times its tolerance, not to rounding.
NATIVE_RTOL = 10 * NATIVE_TOLERANCE


def _unequal_row_weights(problem) -> bool:
    """Whether some level's inequality rows have different ``cᵢ‖aᵢ‖`` (worked out here)."""
    for level in problem.stack:
        for task in level.tasks:
            if task.is_inequality and task.A.shape[0] > 1:
                weight = np.broadcast_to(task.cost, (task.A.shape[0],)) * np.linalg.norm(
                    task.A, axis=1
                )
                if np.ptp(weight) > 1e-9 * np.max(weight):
                    return True
    return False


def _native(problem) -> tq.Solver:
    return tq.Solver(
        problem.stack,
        method="lexicographic",
        solver="daqp",
        limits=problem.limits,
        constraints=problem.constraints,
        native_hierarchy=True,
    )


@family
@given(seed=seeds)
def test_native_hierarchy_is_level_optimal_or_refuses(seed: int) -> None:
    """DAQP's one-call mode gives the cascade's optimum, or refuses the stack and says why.

    The family's random inequality costs are what DAQP cannot reproduce (it weights a
    row by 1/‖aᵢ‖²): such stacks must be refused. The same draw with costs k/‖aᵢ‖
    must be solved, and level-optimal to DAQP's documented accuracy.
    """
    problem = mixed_problem(seed)
    g = _checked(problem)
    if _unequal_row_weights(problem):
        with pytest.raises(UnsupportedError, match=r"1/‖aᵢ‖².*native_hierarchy=True"):
            _native(problem).solve(problem.q, DT)
    else:
        v = _native(problem).solve(problem.q, DT)
        assert_level_optimal(g, v, NATIVE_RTOL, problem.describe(), hard_tol=NATIVE_TOLERANCE)
    weighted = mixed_problem(seed, row_norm_costs=True)
    g = _checked(weighted)
    assert not _unequal_row_weights(weighted)
    v = _native(weighted).solve(weighted.q, DT)
    what = f"native, {weighted.describe()}"
    assert_level_optimal(g, v, NATIVE_RTOL, what, hard_tol=NATIVE_TOLERANCE)


class _Failing(Backend):
    """An exact-looking backend that fails every QP, as a solver at a degenerate vertex does."""

    name = "failing"
    exact = True
    tolerance = 1e-9

    def solve_prepared(self, qp, dense, slot, level):
        raise SolverError("failing: no solution found", backend=self.name, status="no solution")


def test_a_backend_that_fails_is_replaced_by_an_exact_one_and_the_result_says_so() -> None:
    problem = next(
        p
        for p in map(mixed_problem, range(100))
        if "ineq" in p.kinds and p.constraints and len(p.kinds) >= 3
    )
    g = gather(problem.stack, problem.constraints, problem.limits, problem.q, DT)
    kwargs = dict(limits=problem.limits, constraints=problem.constraints, fast_path=False)
    solver = tq.Solver(problem.stack, solver=_Failing(), **kwargs)
    v = solver.solve(problem.q, DT)
    reference = tq.Solver(problem.stack, solver="daqp", **kwargs).solve(problem.q, DT)
    np.testing.assert_allclose(v, reference, atol=1e-7)
    assert_level_optimal(g, v, what=problem.describe())
    fallback = solver.last_result.fallback
    assert fallback is not None
    # Every QP of the step (one per level with fast_path=False, and the last step) was
    # taken over, and each takeover names its level and the backend that solved it.
    taken = fallback.split("; ")
    assert len(taken) == solver.last_result.qp_calls
    assert all(
        t.startswith(("level ", "the minimum-norm step: ")) and "no solution" in t for t in taken
    )


def test_a_real_conflict_is_not_retried_on_other_backends() -> None:
    """Fallbacks are for QPs known to be feasible: a broken hard row still raises."""
    nv = 6
    rows = np.eye(nv)[:1]
    constraints = [
        tq.LinearInequalityTask(rows, lower=[1.0], name="forward"),
        tq.LinearInequalityTask(rows, upper=[-1.0], name="backward"),
    ]
    stack = tq.Stack([[tq.LinearTask(np.eye(nv), np.ones(nv), name="reach")]])
    solver = tq.Solver(stack, solver=_Failing(), constraints=constraints)
    with pytest.raises(tq.exceptions.InfeasibleError, match=r"forward|backward"):
        solver.solve(np.zeros(nv), DT)
