"""QP backends: optimality certified by KKT conditions, agreement, warm starts, failures.

The reference is independent of every solver under test: a point is accepted
as *the* optimum when it is feasible and scipy's bounded least squares finds
Lagrange multipliers of the right signs that make the gradient of the
Lagrangian vanish (KKT; sufficient for a convex QP, and the optimum is unique
because the random Hessians are positive definite).
"""

from __future__ import annotations

import _qp_fixtures as fx
import numpy as np
import pytest
from _backends import EXACT, REGISTERED
from scipy.optimize import lsq_linear

import taskqp as tq
from taskqp.backends import QP, Backend, available_solvers, get_backend
from taskqp.backends.checks import constraint_violation
from taskqp.backends.daqp import (
    HierarchyLevel,
    equalize_rows,
    solve_hierarchy_daqp,
)
from taskqp.backends.qp import prepare
from taskqp.exceptions import (
    InfeasibleError,
    InvalidInputError,
    NonFiniteError,
    ShapeError,
    SolverError,
    UnknownSolverError,
)

NATIVE = REGISTERED
WRAPPED = [f"qpsolvers:{s}" for s in tq.backends.qpsolvers.installed()]
#: The registered backends, qpsolvers' active-set ones by plain name, and every qpsolvers solver.
ALL = [*NATIVE, *(n for n in EXACT if n not in NATIVE), *WRAPPED]


def _backend(name: str) -> Backend:
    if name not in available_solvers():
        pytest.skip(f"{name} is not installed here")
    return get_backend(name)


def random_qp(rng: np.random.Generator, n: int = 6, m_eq: int = 2, m_in: int = 4) -> QP:
    """A strictly convex QP built around a feasible point, with some constraints active."""
    M = rng.standard_normal((n, n))
    H = M @ M.T + 0.2 * np.eye(n)
    g = 3.0 * rng.standard_normal(n)
    x0 = rng.uniform(-0.5, 0.5, n)
    A = rng.standard_normal((m_eq, n))
    C = rng.standard_normal((m_in, n))
    cx = C @ x0
    l = cx - rng.uniform(0.0, 0.3, m_in)
    u = cx + rng.uniform(0.0, 0.3, m_in)
    if m_in:
        l[0] = -np.inf  # one-sided rows too
    lb = x0 - rng.uniform(0.0, 0.4, n)
    ub = x0 + rng.uniform(0.0, 0.4, n)
    ub[1] = np.inf
    return QP(H, g, A, A @ x0, C, l, u, lb, ub)


def kkt_residual(qp: QP, x: np.ndarray, active_tol: float = 1e-6) -> float:
    """Smallest ‖∇L‖ over multipliers of the right signs for the constraints active at x."""
    d = prepare(qp, "reference")
    cols, lo = [], []
    for row in d.A_eq:
        cols.append(row)
        lo.append(-np.inf)
    cx = d.C @ x
    for i, row in enumerate(d.C):
        if cx[i] >= d.u[i] - active_tol:
            cols.append(row)
            lo.append(0.0)
        if cx[i] <= d.l[i] + active_tol:
            cols.append(-row)
            lo.append(0.0)
    eye = np.eye(d.n)
    for i in range(d.n):
        if x[i] >= d.ub[i] - active_tol:
            cols.append(eye[i])
            lo.append(0.0)
        if x[i] <= d.lb[i] + active_tol:
            cols.append(-eye[i])
            lo.append(0.0)
    grad = d.H @ x + d.g
    if not cols:
        return float(np.linalg.norm(grad))
    J = np.array(cols).T
    fit = lsq_linear(J, -grad, bounds=(np.array(lo), np.full(len(lo), np.inf)), tol=1e-14)
    return float(np.linalg.norm(J @ fit.x + grad))


# ---------------------------------------------------------------- optimality
@pytest.mark.parametrize("name", ALL)
def test_backend_returns_the_kkt_certified_optimum(name: str) -> None:
    backend = _backend(name)
    rng = np.random.default_rng(7)
    reference = get_backend("daqp")
    for _ in range(12):
        qp = random_qp(rng)
        x = backend.solve(qp)
        worst, where = constraint_violation(prepare(qp, name), x)
        assert worst <= backend.tolerance * 10, f"{name} violates {where} by {worst}"
        # Certified against KKT with a tolerance matched to the backend's accuracy.
        assert kkt_residual(qp, x, active_tol=max(1e-7, 10 * backend.tolerance)) < (
            1e-7 if backend.exact else 1e-4
        )
        x_ref = reference.solve(qp, slot="ref")
        assert kkt_residual(qp, x_ref, active_tol=1e-7) < 1e-7
        agree = 1e-8 if backend.exact else 100 * backend.tolerance
        np.testing.assert_allclose(x, x_ref, atol=agree, err_msg=name)


@pytest.mark.parametrize("name", ALL)
def test_warm_started_solves_of_perturbed_problems_match_cold_solves(name: str) -> None:
    rng = np.random.default_rng(11)
    warm = _backend(name)
    base = random_qp(rng)
    agree = 1e-8 if warm.exact else 100 * warm.tolerance
    for _ in range(8):
        qp = QP(
            base.H + 0.05 * np.diag(rng.uniform(0, 1, base.n)),
            base.g + 0.3 * rng.standard_normal(base.n),
            base.A_eq,
            base.b_eq + 0.02 * rng.standard_normal(base.b_eq.size),
            base.C,
            base.l,
            base.u,
            base.lb,
            base.ub,
        )
        x_warm = warm.solve(qp, slot="level")
        x_cold = get_backend(name).solve(qp)  # a fresh workspace
        np.testing.assert_allclose(x_warm, x_cold, atol=agree, err_msg=name)


@pytest.mark.parametrize("name", NATIVE)
def test_slot_is_rebuilt_when_dimensions_change(name: str) -> None:
    backend = _backend(name)
    rng = np.random.default_rng(3)
    for n, m_eq, m_in in [(5, 1, 3), (7, 2, 2), (7, 0, 4), (5, 1, 3)]:
        qp = random_qp(rng, n, m_eq, m_in)
        x = backend.solve(qp, slot=0)
        np.testing.assert_allclose(
            x, get_backend("daqp").solve(qp), atol=1e-8 if backend.exact else 1e-5
        )


@pytest.mark.parametrize("name", ALL)
def test_semidefinite_hessian_against_closed_form(name: str) -> None:
    """Separable: curved coordinates go to clip(−g/h), flat ones to the bound −sign(g) points to."""
    backend = _backend(name)
    if name.endswith("quadprog") or name == "kernel":  # Goldfarb–Idnani needs H ≻ 0
        with pytest.raises(SolverError, match="positive definite"):
            backend.solve(QP(np.diag([1.0, 0.0]), np.ones(2), lb=-np.ones(2), ub=np.ones(2)))
        return
    h = np.array([2.0, 0.5, 0.0, 0.0, 1.0])
    g = np.array([1.0, -2.0, 0.7, -0.3, 0.1])
    lb, ub = -np.ones(5), np.array([1.0, 1.0, 2.0, 1.5, 1.0])
    expected = np.where(h > 0, np.clip(-g / np.where(h > 0, h, 1.0), lb, ub), 0.0)
    expected[2], expected[3] = lb[2], ub[3]
    x = backend.solve(QP(np.diag(h), g, lb=lb, ub=ub))
    np.testing.assert_allclose(x, expected, atol=1e-8 if backend.exact else 1e-5)


# ---------------------------------------------------------------- edge cases
@pytest.mark.parametrize("name", ALL)
def test_empty_blocks_infinite_bounds_and_no_variables(name: str) -> None:
    backend = _backend(name)
    H = np.array([[2.0, 0.5], [0.5, 1.0]])
    g = np.array([1.0, -1.0])
    free = -np.linalg.solve(H, g)
    tol = 1e-9 if backend.exact else 1e-5
    np.testing.assert_allclose(backend.solve(QP(H, g)), free, atol=tol)
    empty = QP(H, g, np.zeros((0, 2)), np.zeros(0), np.zeros((0, 2)), np.zeros(0), np.zeros(0))
    np.testing.assert_allclose(backend.solve(empty, slot=1), free, atol=tol)
    inf_box = QP(H, g, lb=np.full(2, -np.inf), ub=np.full(2, np.inf))
    np.testing.assert_allclose(backend.solve(inf_box, slot=2), free, atol=tol)
    # one finite side: x1 ≥ 0 active (free optimum has x1 < 0)
    assert free[0] < 0
    half = backend.solve(QP(H, g, lb=np.array([0.0, -np.inf])), slot=3)
    np.testing.assert_allclose(half, [0.0, -g[1] / H[1, 1]], atol=tol)
    assert backend.solve(QP(np.zeros((0, 0)), np.zeros(0))).shape == (0,)
    with pytest.raises(InfeasibleError):
        backend.solve(QP(np.zeros((0, 0)), np.zeros(0), np.zeros((1, 0)), np.ones(1)))


def test_bad_input_is_rejected_before_any_solver_sees_it() -> None:
    backend = get_backend("daqp")
    H = np.eye(2)
    with pytest.raises(NonFiniteError, match="g"):
        backend.solve(QP(H, np.array([np.nan, 0.0])))
    with pytest.raises(NonFiniteError, match="C"):
        backend.solve(QP(H, np.zeros(2), C=np.array([[np.inf, 0.0]]), u=np.ones(1)))
    with pytest.raises(ShapeError, match="A_eq"):
        backend.solve(QP(H, np.zeros(2), A_eq=np.ones((1, 3)), b_eq=np.ones(1)))
    with pytest.raises(ShapeError, match="lb"):
        backend.solve(QP(H, np.zeros(2), lb=np.zeros(3)))
    with pytest.raises(InvalidInputError, match="symmetric"):
        backend.solve(QP(np.array([[1.0, 0.5], [0.0, 1.0]]), np.zeros(2)))


# ---------------------------------------------------------------- failures
def _infeasible_qps() -> dict[str, QP]:
    n = 3
    return {
        "crossed-bounds": QP(np.eye(n), np.zeros(n), lb=np.ones(n), ub=np.zeros(n)),
        "conflicting-rows": QP(
            np.eye(n),
            np.zeros(n),
            C=np.array([[1.0, 0, 0], [1.0, 0, 0]]),
            l=np.array([1.0, -np.inf]),
            u=np.array([np.inf, 0.0]),
        ),
        "equality-vs-bounds": QP(
            np.eye(n),
            np.zeros(n),
            A_eq=np.array([[1.0, 1.0, 0.0]]),
            b_eq=np.array([3.0]),
            lb=-np.ones(n),
            ub=np.ones(n),
        ),
    }


@pytest.mark.parametrize("name", ALL)
@pytest.mark.parametrize("case", sorted(_infeasible_qps()))
def test_infeasible_problems_raise_infeasible_error(name: str, case: str) -> None:
    backend = _backend(name)
    with pytest.raises(InfeasibleError) as info:
        backend.solve(_infeasible_qps()[case], level=3)
    assert info.value.backend == backend.name
    assert info.value.level == 3
    assert backend.name in str(info.value)


@pytest.mark.parametrize(
    ("name", "options"),
    [
        ("osqp", {"max_iter": 1, "polishing": False}),
        ("proxqp", {"max_iter": 1}),
        ("daqp", {"iter_limit": 1}),
    ],
)
def test_status_failure_raises_solver_error_naming_backend_status_and_level(
    name: str, options: dict
) -> None:
    backend = get_backend(name, **options)
    qp = random_qp(np.random.default_rng(5), n=8, m_eq=2, m_in=6)
    with pytest.raises(SolverError) as info:
        backend.solve(qp, level=2)
    err = info.value
    assert not isinstance(err, InfeasibleError)
    assert err.backend == name and err.level == 2 and err.status
    assert name in str(err) and "level 2" in str(err) and err.status in str(err)


# ---------------------------------------------------------------- registry
def test_registry_names_aliases_and_default() -> None:
    installed = available_solvers()
    for name in ("daqp", "proxqp", "osqp", "quadprog"):
        assert name in installed, f"{name} belongs to the test extra and must be installed"
    assert get_backend(None).name == "daqp"
    assert get_backend("proxsuite").name == "proxqp"
    assert get_backend("quadprog").name == "qpsolvers:quadprog"
    assert get_backend("qpsolvers:daqp").name == "qpsolvers:daqp"
    ready = get_backend("osqp")
    assert get_backend(ready) is ready
    assert tq.available_solvers() == installed


@pytest.mark.parametrize("name", ["nope", "qpsolvers:nope", "gurobi_imaginary"])
def test_unknown_solver_lists_installed_ones(name: str) -> None:
    with pytest.raises(UnknownSolverError) as info:
        get_backend(name)
    for installed in ("daqp", "proxqp", "osqp", "quadprog"):
        assert installed in str(info.value)
    assert name.split(":")[-1] in str(info.value)


# ---------------------------------------------------------------- DAQP specifics
def test_daqp_recovers_when_it_wrongly_reports_a_feasible_qp_infeasible() -> None:
    qp = QP(
        np.diag(fx.DEGENERATE_H_DIAG),
        np.array(fx.DEGENERATE_G),
        C=np.array(fx.DEGENERATE_C),
        l=np.array(fx.DEGENERATE_L),
        u=np.array(fx.DEGENERATE_U),
    )
    x_ref = get_backend("proxqp").solve(qp)  # a different algorithm, run to 1e-10
    x = get_backend("daqp").solve(qp)
    np.testing.assert_allclose(x, x_ref, atol=1e-8)
    assert kkt_residual(qp, x, active_tol=1e-9) < 1e-7


def test_equalize_rows_keeps_the_weighted_objective_and_equalises_row_norms() -> None:
    rng = np.random.default_rng(2)
    A = rng.standard_normal((4, 6)) * np.array([[10.0], [0.1], [1.0], [3.0]])
    b = rng.standard_normal(4)
    w = np.array([1.0, 4.0, 0.5, 2.0])
    level = equalize_rows(A, b, w)
    norms = np.linalg.norm(level.A, axis=1)
    np.testing.assert_allclose(norms, norms[0], rtol=1e-10)
    gaps = []
    for _ in range(5):
        x = rng.standard_normal(6)
        weighted = float(np.sum(w * (A @ x - b) ** 2))
        gaps.append(weighted - float(np.sum((level.A @ x - level.lower) ** 2)))
    np.testing.assert_allclose(gaps, gaps[0], atol=1e-9)  # differ by a constant only


def _cascade(levels: list[HierarchyLevel], lb: np.ndarray, ub: np.ndarray) -> np.ndarray:
    """Strict hierarchy by one ordinary QP per level (quadprog), then the minimum-norm x.

    Level k: min ‖s‖² over (x, s) with lower − s ≤ A x ≤ upper + s, the bounds, and
    every level above kept at the values it reached (rows that were violated are
    pinned within ±1e-9, rows that held keep their sides). quadprog needs a
    positive definite Hessian, so x gets a 1e-10 weight: a perturbation far below
    the tolerance this test uses.
    """
    backend = get_backend("quadprog")
    n = lb.size
    kept_A, kept_lo, kept_hi = [], [], []
    for k, lev in enumerate(levels):
        m = lev.A.shape[0]
        rows = [np.hstack([lev.A, np.eye(m)]), np.hstack([lev.A, -np.eye(m)])]
        lo = [lev.lower, np.full(m, -np.inf)]
        hi = [np.full(m, np.inf), lev.upper]
        for A, a_lo, a_hi in zip(kept_A, kept_lo, kept_hi, strict=True):
            rows.append(np.hstack([A, np.zeros((A.shape[0], m))]))
            lo.append(a_lo)
            hi.append(a_hi)
        z = backend.solve(
            QP(
                np.diag(np.r_[np.full(n, 1e-10), np.ones(m)]),
                np.zeros(n + m),
                C=np.vstack(rows),
                l=np.concatenate(lo),
                u=np.concatenate(hi),
                lb=np.r_[lb, np.zeros(m)],
                ub=np.r_[ub, np.full(m, np.inf)],
            ),
            slot=k,
        )
        ax = lev.A @ z[:n]
        violated = (ax > lev.upper) | (ax < lev.lower)
        kept_A.append(lev.A)
        kept_lo.append(np.where(violated, ax - 1e-9, lev.lower))
        kept_hi.append(np.where(violated, ax + 1e-9, lev.upper))
    final = QP(
        np.eye(n),
        np.zeros(n),
        C=np.vstack(kept_A),
        l=np.concatenate(kept_lo),
        u=np.concatenate(kept_hi),
        lb=lb,
        ub=ub,
    )
    return backend.solve(final, slot="min-norm")


def test_daqp_native_hierarchy_matches_a_cascade_of_ordinary_qps() -> None:
    rng = np.random.default_rng(5)
    n = 8
    for _ in range(15):
        lb, ub = -rng.uniform(0.2, 1.0, n), rng.uniform(0.2, 1.0, n)
        A1, b1 = rng.standard_normal((2, n)), rng.standard_normal(2)
        A2, b2 = rng.standard_normal((2, n)), 3.0 * rng.standard_normal(2)
        A3 = rng.standard_normal((2, n))
        A3 /= np.linalg.norm(A3, axis=1, keepdims=True)  # DAQP weighs rows by 1/‖a‖²
        A4, b4 = rng.standard_normal((3, n)), rng.standard_normal(3)
        ineq = HierarchyLevel(A3, np.array([1.0, -np.inf]), np.array([np.inf, -1.0]))
        plain = [
            HierarchyLevel.equality(A1, b1),
            HierarchyLevel.equality(A2, b2),
            ineq,
            HierarchyLevel.equality(A4, b4),
        ]
        x_ref = _cascade(plain, lb, ub)
        levels = [equalize_rows(A1, b1), equalize_rows(A2, b2), ineq, equalize_rows(A4, b4)]
        x = solve_hierarchy_daqp(levels, lb, ub)
        assert np.all(x >= lb - 1e-9) and np.all(x <= ub + 1e-9)
        # DAQP's hierarchical mode regularises each slack minimisation (see its docstring).
        np.testing.assert_allclose(x, x_ref, atol=3e-5)


def test_daqp_hierarchy_spends_leftover_freedom_on_the_minimum_norm() -> None:
    rng = np.random.default_rng(8)
    A = rng.standard_normal((3, 7))
    b = rng.standard_normal(3)
    x = solve_hierarchy_daqp([HierarchyLevel.equality(A, b)], n=7)
    np.testing.assert_allclose(x, np.linalg.pinv(A) @ b, atol=1e-6)


def test_daqp_hierarchy_raises_when_the_hard_level_cannot_hold() -> None:
    hard = HierarchyLevel.equality(np.array([[1.0, 1.0]]), [5.0], name="feet")
    with pytest.raises(InfeasibleError, match="hard"):
        solve_hierarchy_daqp(
            [HierarchyLevel.equality(np.eye(2), [0.0, 0.0])],
            lb=-np.ones(2),
            ub=np.ones(2),
            hard=hard,
        )


def test_daqp_hierarchy_reads_a_single_hard_row_given_as_a_vector() -> None:
    # x ≈ (5, 5, 5) under the hard row x0 + x1 + x2 = 0: the projection of (5, 5, 5)
    # onto that plane, the same whether the row is written 1-D or 2-D.
    row = np.array([1.0, 1.0, 1.0])
    soft = [HierarchyLevel.equality(np.eye(3), [5.0, 5.0, 5.0])]
    expected = np.array([5.0, 5.0, 5.0]) - row * (row @ [5.0, 5.0, 5.0]) / (row @ row)
    for A in (row, row[None, :]):
        hard = HierarchyLevel(A, np.zeros(1), np.zeros(1), name="plane")
        np.testing.assert_allclose(solve_hierarchy_daqp(soft, hard=hard), expected, atol=1e-5)
    assert solve_hierarchy_daqp([HierarchyLevel(row, [1.0], [1.0])]).shape == (3,)


@pytest.mark.parametrize("name", ["proxqp", "osqp"])
def test_first_order_warm_starts_never_return_a_wrong_active_set(name: str) -> None:
    """Sixty warm-started steps at n = 38: on one of them ProxQP reported success with
    the right residuals but a wrong active set (complementarity 5e-5, x off by 1.5e-4)
    until the backends checked complementarity with the solver's own multipliers."""
    rng = np.random.default_rng(38)
    n, m_eq, m_in = 38, 9, 19
    M = rng.standard_normal((n, n))
    H = M @ M.T / n + 0.1 * np.eye(n)
    x0 = rng.uniform(-0.5, 0.5, n)
    A = rng.standard_normal((m_eq, n))
    C = rng.standard_normal((m_in, n))
    g = 3.0 * rng.standard_normal(n)
    l, u = C @ x0 - rng.uniform(0, 0.2, m_in), C @ x0 + rng.uniform(0, 0.2, m_in)
    lb, ub = x0 - rng.uniform(0, 0.3, n), x0 + rng.uniform(0, 0.3, n)
    warm, exact = get_backend(name), get_backend("daqp")
    for _ in range(60):
        qp = QP(H, g + 0.05 * rng.standard_normal(n), A, A @ x0, C, l, u, lb, ub)
        np.testing.assert_allclose(warm.solve(qp, slot="w"), exact.solve(qp), atol=1e-6)


def _fixture(prefix: str) -> QP:
    return QP(
        np.array(getattr(fx, f"{prefix}_H")),
        np.array(getattr(fx, f"{prefix}_G")),
        C=np.array(getattr(fx, f"{prefix}_C")),
        l=np.array(getattr(fx, f"{prefix}_L")),
        u=np.array(getattr(fx, f"{prefix}_U")),
    )


@pytest.mark.parametrize("name", ["daqp", "proxqp", "osqp", "quadprog"])
@pytest.mark.parametrize("prefix", ["PROXQP_SPURIOUS", "DAQP_VERTEX"])
def test_captured_pitfalls_are_solved_by_every_backend(name: str, prefix: str) -> None:
    qp = _fixture(prefix)
    backend = get_backend(name)
    if (name, prefix) == ("proxqp", "PROXQP_SPURIOUS"):
        # ProxQP calls this feasible QP infeasible; its closest-feasible mode would solve
        # it but ignores max_iter (seconds on a Talos level), so the backend refuses
        # instead — quickly, and without claiming infeasibility.
        with pytest.raises(SolverError) as info:
            backend.solve(qp)
        assert not isinstance(info.value, InfeasibleError)
        assert "proxqp" in str(info.value)
        return
    x = backend.solve(qp)
    x_ref = get_backend("quadprog").solve(qp, slot="ref")
    assert kkt_residual(qp, x_ref, active_tol=1e-9) < 1e-9
    np.testing.assert_allclose(x, x_ref, atol=1e-8 if backend.exact else 1e-6)


def test_dependent_equalities_consistent_are_solved_inconsistent_are_infeasible() -> None:
    A = np.array([[1.0, 1.0, 0.0], [2.0, 2.0, 0.0], [0.0, 1.0, 1.0]])
    H, g = np.diag([1.0, 2.0, 3.0]), np.array([0.5, -1.0, 0.2])
    single = get_backend("quadprog").solve(QP(H, g, A[[0, 2]], np.array([1.0, 0.5])))
    for name in ("daqp", "proxqp", "osqp"):
        backend = get_backend(name)
        x = backend.solve(QP(H, g, A, np.array([1.0, 2.0, 0.5])))
        np.testing.assert_allclose(x, single, atol=1e-8 if backend.exact else 1e-6)
        with pytest.raises(InfeasibleError):
            backend.solve(QP(H, g, A, np.array([1.0, 2.5, 0.5])), slot="bad")


@pytest.mark.parametrize("name", ALL)
def test_rows_with_equal_sides_and_fixed_variables(name: str) -> None:
    """l = u rows and lb = ub bounds (a velocity box collapsed to one value)."""
    backend = _backend(name)
    H, g = np.diag([1.0, 2.0, 3.0]), np.array([1.0, -1.0, 0.5])
    C = np.array([[1.0, 1.0, 0.0], [0.0, 1.0, -1.0]])
    qp = QP(
        H,
        g,
        C=C,
        l=np.array([0.3, -np.inf]),
        u=np.array([0.3, 0.1]),
        lb=np.array([-1.0, 0.2, -1.0]),
        ub=np.array([1.0, 0.2, 1.0]),
    )
    # By hand: x1 = 0.2 fixed, x0 = 0.3 − x1 = 0.1 pinned; x2 minimises 1.5 x2² + 0.5 x2
    # subject to x1 − x2 ≤ 0.1, i.e. x2 ≥ 0.1: so x2 = 0.1.
    np.testing.assert_allclose(
        backend.solve(qp), [0.1, 0.2, 0.1], atol=1e-9 if backend.exact else 1e-6
    )


def test_proxqp_work_per_solve_is_bounded():
    """Both of ProxQP's iteration limits reach its solver (its defaults allow minutes per QP)."""
    pytest.importorskip("proxsuite")
    from taskqp.backends.proxsuite import ProxqpBackend

    backend = ProxqpBackend(max_iter=30, max_iter_in=7)
    x = backend.solve(QP(np.eye(2), np.array([1.0, -1.0])), slot="s")
    np.testing.assert_allclose(x, [-1.0, 1.0], atol=1e-8)
    settings = backend._work["s"][1].settings
    assert (settings.max_iter, settings.max_iter_in) == (30, 7)
    default = ProxqpBackend()
    assert default.max_iter * default.max_iter_in <= 10_000
