"""The backend registry and the shared answer checks, seen from outside the package.

A backend registered here (not in ``taskqp.backends``) must be selectable by
name everywhere a built-in one is: ``get_backend``, ``tq.Solver``,
``available_solvers``, ``taskqp solvers`` and, when exact, the cascade's
fallback. And a backend that returns a wrong point must be stopped by the
checks every backend's answer goes through, whatever the backend says.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
from _backends import KERNEL
from hypothesis import assume, given
from hypothesis import strategies as st

import taskqp as tq
from taskqp.backends import (
    QP,
    Backend,
    DenseQP,
    QPSolution,
    available_solvers,
    fallback_backends,
    get_backend,
    register_backend,
    unregister_backend,
)
from taskqp.backends.checks import stationarity_error
from taskqp.backends.qp import prepare
from taskqp.backends.registry import backend_entry, registered_backends
from taskqp.cli import main
from taskqp.exceptions import (
    BackendDefinitionError,
    SolverError,
    UnknownMethodError,
    UnknownSolverError,
)


class _Delegating(Backend):
    """A backend written outside taskqp: DAQP underneath, counting what it solved."""

    name = "outside"
    exact = True
    tolerance = 1e-9

    def __init__(self) -> None:
        self._inner = get_backend("daqp")
        self.solved = 0

    def solve_prepared(self, qp, dense, slot, level):
        self.solved += 1
        return self._inner.solve_prepared(qp, dense, slot, level)


class _Zeros(Backend):
    """Claims success and returns x = 0 (with zero multipliers), whatever the QP."""

    name = "zeros"
    exact = True
    tolerance = 1e-9

    def __init__(self, exact: bool = True) -> None:
        self.exact = exact
        self.discarded: list[object] = []

    def solve_prepared(self, qp, dense, slot, level):
        n = dense.n
        return QPSolution(
            np.zeros(n), np.zeros(dense.n_eq), np.zeros(dense.n_in), np.zeros(n), "optimal", 1
        )

    def discard(self, slot):
        self.discarded.append(slot)


class _Failing(Backend):
    name = "failing"
    exact = True

    def solve_prepared(self, qp, dense, slot, level):
        raise SolverError("failing: no solution found", backend=self.name, status="no solution")


@pytest.fixture
def outside() -> Iterator[list[_Delegating]]:
    """Registers "outside" (exact, tried first among the fallbacks); yields what it made."""
    made: list[_Delegating] = []

    def factory(**settings):
        backend = _Delegating(**settings)
        made.append(backend)
        return backend

    register_backend(
        "outside", factory, exact=True, preference=0, note="a backend from another package"
    )
    yield made
    unregister_backend("outside")


def _stack_with_limits(nv: int = 6):
    """A stack whose level QPs have active bounds, so that every level needs a backend."""
    rng = np.random.default_rng(7)
    stack = tq.Stack(
        [
            [tq.LinearTask(rng.standard_normal((2, nv)), 3.0 * np.ones(2), name="reach")],
            [tq.LinearTask(np.eye(nv), rng.standard_normal(nv), name="posture")],
        ]
    )
    box = tq.LinearInequalityTask(np.eye(nv), lower=-0.2 * np.ones(nv), upper=0.2 * np.ones(nv))
    return stack, [box]


def test_a_backend_registered_outside_is_selectable_by_name_everywhere(outside, capsys) -> None:
    assert "outside" in available_solvers()
    assert "outside" in available_solvers(exact=True)
    assert "outside" not in available_solvers(exact=False)
    assert isinstance(get_backend("Outside"), _Delegating)  # names are case-insensitive

    stack, constraints = _stack_with_limits()
    q = np.zeros(6)
    kwargs = dict(constraints=constraints, fast_path=False)
    mine = tq.Solver(stack, solver="outside", **kwargs)
    v = mine.solve(q, 0.01)
    assert mine.last_result.backend == "outside"
    assert outside[-1].solved == mine.last_result.qp_calls > 0
    reference = tq.Solver(stack, solver="daqp", **kwargs).solve(q, 0.01)
    np.testing.assert_allclose(v, reference, atol=1e-10)
    np.testing.assert_allclose(tq.solve(stack, q, 0.01, solver="outside", **kwargs), v)

    assert main(["solvers"]) == 0
    out = " ".join(capsys.readouterr().out.split())
    assert "outside" in out and "a backend from another package" in out
    made = len(outside)
    assert main(["demo", "--method", "lexicographic", "--solver", "outside", "--steps", "3"]) == 0
    assert len(outside) > made  # the command line made (and ran) the registered backend


def test_the_cascade_falls_back_on_a_registered_exact_backend(outside) -> None:
    assert fallback_backends()[0] == "outside"  # preference 0: before the kernel
    stack, constraints = _stack_with_limits()
    solver = tq.Solver(stack, solver=_Failing(), constraints=constraints, fast_path=False)
    v = solver.solve(np.zeros(6), 0.01)
    taken = solver.last_result.fallback.split("; ")
    assert len(taken) == solver.last_result.qp_calls
    assert all(": outside (" in t for t in taken), taken
    reference = tq.Solver(stack, solver="daqp", constraints=constraints, fast_path=False)
    np.testing.assert_allclose(v, reference.solve(np.zeros(6), 0.01), atol=1e-9)


def test_a_first_order_registration_is_listed_but_never_a_fallback() -> None:
    class _Loose(_Delegating):
        exact = False

    register_backend("loose", _Loose, exact=False, preference=0)
    try:
        assert "loose" in available_solvers(exact=False)
        assert "loose" not in available_solvers(exact=True)
        assert "loose" not in fallback_backends()
    finally:
        unregister_backend("loose")
    assert "loose" not in available_solvers()


def test_fallbacks_are_the_exact_backends_in_preference_order(outside) -> None:
    register_backend("between", _Delegating, exact=True, preference=15)
    try:
        order = fallback_backends()
        # The stated preferences: outside 0, kernel 10, between 15, daqp 20, quadprog 50.
        expected = ["outside", *KERNEL, "between", "daqp", "quadprog"]
        assert [name for name in order if name in expected] == expected
        assert set(order) <= set(available_solvers(exact=True))
        assert "daqp" not in fallback_backends(exclude="daqp")
        assert "quadprog" not in fallback_backends(exclude="qpsolvers:quadprog")
    finally:
        unregister_backend("between")


def test_registering_a_taken_or_malformed_name_is_refused() -> None:
    with pytest.raises(BackendDefinitionError, match="'daqp' is already registered"):
        register_backend("daqp", _Delegating, exact=True)
    with pytest.raises(BackendDefinitionError, match="'proxsuite' is already registered"):
        register_backend("mine", _Delegating, exact=True, aliases=["proxsuite"])
    with pytest.raises(BackendDefinitionError, match="without ':'"):
        register_backend("qpsolvers:mine", _Delegating, exact=True)
    with pytest.raises(BackendDefinitionError, match="factory must be callable"):
        register_backend("mine", "not a factory", exact=True)  # type: ignore[arg-type]
    assert backend_entry("mine") is None


def test_a_registration_whose_exact_flag_lies_is_refused_when_the_backend_is_made() -> None:
    register_backend("liar", _Delegating, exact=False)  # _Delegating.exact is True
    try:
        with pytest.raises(BackendDefinitionError, match="exact=True, registered with exact=False"):
            get_backend("liar")
    finally:
        unregister_backend("liar")


def test_a_registered_backend_whose_module_is_missing_says_so() -> None:
    register_backend("absent", _Delegating, exact=True, module="no_such_solver_module_here")
    try:
        assert "absent" not in available_solvers()
        assert "absent" not in fallback_backends()
        with pytest.raises(UnknownSolverError, match="no_such_solver_module_here"):
            get_backend("absent")
        # Still a backend name: passing it as the method gets the "did you mean solver=" hint.
        with pytest.raises(UnknownMethodError, match="solver='absent'"):
            tq.solve([[tq.PostureTask()]], np.zeros(3), 0.01, "absent")
    finally:
        unregister_backend("absent")


def test_a_backend_class_with_no_solve_method_is_refused_at_class_creation() -> None:
    with pytest.raises(BackendDefinitionError, match="Empty implements neither solve_prepared"):

        class Empty(Backend):
            name = "empty"


# ----------------------------------------------------------------- the shared checks
def test_a_backend_returning_zeros_is_caught_and_its_slot_discarded() -> None:
    backend = _Zeros()
    qp = QP(np.eye(2), np.array([-1.0, 0.0]), A_eq=np.array([[1.0, 1.0]]), b_eq=np.array([1.0]))
    with pytest.raises(SolverError, match=r"zeros reported success.*violates A_eq\[0\] by 0.707"):
        backend.solve(qp, slot="level 3", level=3)
    assert backend.discarded == ["level 3"]
    # Bounds and inequality rows are held to the same check.
    with pytest.raises(SolverError, match=r"violates x\[1\]"):
        backend.solve(QP(np.eye(2), np.zeros(2), lb=np.array([-1.0, 0.5])))
    with pytest.raises(SolverError, match=r"violates C\[0\]"):
        backend.solve(QP(np.eye(2), np.zeros(2), C=np.ones((1, 2)), u=np.array([-1.0])))


@pytest.mark.parametrize("exact", [True, False])
def test_a_feasible_but_wrong_x_is_caught_by_the_kkt_test(exact: bool) -> None:
    # x = 0 is feasible here but not optimal: only the KKT test (with the zero
    # multipliers it reported) can tell. Exact backends are held to stationarity,
    # first-order ones to stationarity and complementarity.
    qp = QP(np.eye(2), np.array([-1.0, 0.5]), C=np.ones((1, 2)), l=np.array([-5.0]))
    with pytest.raises(SolverError, match=r"zeros did not solve.*not optimal \(KKT error 0.5"):
        _Zeros(exact=exact).solve(qp, level=2)


def test_multipliers_on_the_wrong_side_are_caught_for_first_order_backends() -> None:
    # min ½‖x‖² − (2, 2)ᵀx subject to x0 + x1 ≤ 6: x = (3, 3) is feasible and makes the
    # row active, and z = −1 makes it stationary (3 − 2 − 1 = 0), but a negative z
    # belongs to a lower side, which this row does not have (the optimum is (2, 2)).
    class Wrong(Backend):
        name, exact, tolerance = "wrong", False, 1e-9

        def solve_prepared(self, qp, dense, slot, level):
            return QPSolution(np.array([3.0, 3.0]), np.zeros(0), np.array([-1.0]))

    qp = QP(np.eye(2), np.array([-2.0, -2.0]), C=np.ones((1, 2)), u=np.array([6.0]))
    dense = prepare(qp, "wrong")
    assert stationarity_error(dense, np.array([3.0, 3.0]), np.zeros(0), np.array([-1.0]), None) == 0
    with pytest.raises(SolverError, match="not optimal"):
        Wrong().solve(qp)


def test_in_a_cascade_a_wrong_answer_is_replaced_by_an_exact_backend() -> None:
    stack, constraints = _stack_with_limits()
    # The posture target is far from 0, so x = 0 breaks the level's optimum, and with
    # the box the reach level's QP has rows x = 0 cannot meet.
    stack = tq.Stack(
        [[tq.LinearTask(np.eye(6)[:2], 0.1 * np.ones(2), name="reach")], [stack[1].tasks[0]]]
    )
    constraints = [
        tq.LinearInequalityTask(np.eye(6)[:1], lower=[0.05], upper=[0.2], name="push"),
    ]
    solver = tq.Solver(stack, solver=_Zeros(), constraints=constraints, fast_path=False)
    v = solver.solve(np.zeros(6), 0.01)
    assert solver.last_result.fallback is not None and "level 0" in solver.last_result.fallback
    assert v[0] >= 0.05 - 1e-9
    reference = tq.Solver(stack, solver="daqp", constraints=constraints, fast_path=False)
    np.testing.assert_allclose(v, reference.solve(np.zeros(6), 0.01), atol=1e-9)


def test_a_backend_written_against_the_bare_x_interface_still_works_and_is_checked() -> None:
    class Bare(Backend):
        name = "bare"

        def solve_prepared(self, qp, dense, slot, level):
            return np.linalg.solve(dense.H, -dense.g) if self.right else np.zeros(dense.n)

    bare = Bare()
    bare.right = True
    qp = QP(2.0 * np.eye(3), np.array([1.0, -2.0, 0.5]))
    np.testing.assert_allclose(bare.solve(qp), [-0.5, 1.0, -0.25])
    bare.right = False
    with pytest.raises(SolverError, match="violates"):
        bare.solve(QP(np.eye(2), np.zeros(2), lb=np.ones(2)))


def test_dense_qp_is_a_qp_and_goes_back_into_any_backend() -> None:
    qp = QP(np.diag([1.0, 2.0]), np.array([1.0, 1.0]), lb=np.zeros(2))
    dense = prepare(qp, "test")
    assert isinstance(dense, QP) and isinstance(dense, DenseQP)
    assert dense.has_bounds and dense.n_eq == 0 and dense.C.shape == (0, 2)
    np.testing.assert_allclose(get_backend("daqp").solve(dense), get_backend("daqp").solve(qp))


# ----------------------------------------------------------------- multipliers
#: Every registered backend installed here, and quadprog through qpsolvers.
REPORTING = [e.name for e in registered_backends()] + ["quadprog"]


@pytest.mark.parametrize("name", REPORTING)
@given(seed=st.integers(0, 2**31 - 1))
def test_reported_multipliers_satisfy_stationarity_with_the_stated_signs(
    name: str, seed: int
) -> None:
    """``H x + g + A_eqᵀ y + Cᵀ z + z_box = 0``, z > 0 only on an active upper side,
    z < 0 only on an active lower side, computed here from the QP, not by taskqp's checks."""
    rng = np.random.default_rng(seed)
    n, m_eq, m_in = 6, 2, 4
    M = rng.standard_normal((n, n))
    H = M @ M.T + 0.5 * np.eye(n)
    x0 = rng.uniform(-0.3, 0.3, n)
    A = rng.standard_normal((m_eq, n))
    C = rng.standard_normal((m_in, n))
    l, u = C @ x0 - rng.uniform(0.05, 0.2, m_in), C @ x0 + rng.uniform(0.05, 0.2, m_in)
    lb, ub = x0 - rng.uniform(0.05, 0.3, n), x0 + rng.uniform(0.05, 0.3, n)
    qp = QP(H, 5.0 * rng.standard_normal(n), A, A @ x0, C, l, u, lb, ub)
    backend = get_backend(name)
    try:
        sol = backend.solution(qp)
    except SolverError as refusal:
        # ProxQP calls some of these feasible QPs infeasible and refuses them (its
        # limitation, documented with the backend); a refusal must not claim
        # infeasibility, and too many would fail the test (hypothesis' filter check).
        assert not backend.exact and not isinstance(refusal, tq.exceptions.InfeasibleError)
        assume(False)
    if sol.y_eq is None:
        pytest.skip(f"{name} reports no multipliers")
    tol = 1e-7 if backend.exact else 1e-4
    grad = H @ sol.x + qp.g + A.T @ sol.y_eq + C.T @ sol.z_in + sol.z_box
    assert np.max(np.abs(grad)) <= tol * (1.0 + np.max(np.abs(qp.g)))
    cx = C @ sol.x
    for z, value, lower, upper in ((sol.z_in, cx, l, u), (sol.z_box, sol.x, lb, ub)):
        big = np.abs(z) > 1e-6
        assert np.all(np.abs(value - upper)[big & (z > 0)] <= 1e-6)
        assert np.all(np.abs(value - lower)[big & (z < 0)] <= 1e-6)


# ----------------------------------------------------------------- the guide's example
def test_the_guides_example_backend_registers_on_import_and_passes_the_shared_checks() -> None:
    """docs/guides/quadprog_backend.py, as the "Add a backend" guide shows it."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "docs" / "guides" / "quadprog_backend.py"
    spec = importlib.util.spec_from_file_location("quadprog_backend", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    try:
        assert "quadprog_direct" in available_solvers(exact=True)
        assert "quadprog_direct" in fallback_backends()
        rng = np.random.default_rng(3)
        for _ in range(20):
            n = 5
            M = rng.standard_normal((n, n))
            x0 = rng.uniform(-0.3, 0.3, n)
            A, C = rng.standard_normal((1, n)), rng.standard_normal((3, n))
            l, u = C @ x0 - rng.uniform(0.05, 0.2, 3), C @ x0 + rng.uniform(0.05, 0.2, 3)
            u[0] = np.inf  # one-sided row and bound: the example skips infinite sides
            lb, ub = x0 - 0.2, x0 + 0.2
            lb[1] = -np.inf
            qp = QP(M @ M.T + np.eye(n), 4 * rng.standard_normal(n), A, A @ x0, C, l, u, lb, ub)
            # solution() held its multipliers to stationarity; daqp is the second opinion.
            sol = get_backend("quadprog_direct").solution(qp)
            np.testing.assert_allclose(sol.x, get_backend("daqp").solve(qp), atol=1e-9)
            assert sol.z_box is not None and sol.iterations >= 1
        stack, constraints = _stack_with_limits()
        v = tq.Solver(stack, solver="quadprog_direct", constraints=constraints).solve(
            np.zeros(6), 0.01
        )
        reference = tq.Solver(stack, solver="daqp", constraints=constraints)
        np.testing.assert_allclose(v, reference.solve(np.zeros(6), 0.01), atol=1e-9)
    finally:
        unregister_backend("quadprog_direct")
