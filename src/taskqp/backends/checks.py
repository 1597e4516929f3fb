"""Checks of a QP's answer, shared by every backend and open to users and tests.

- :func:`constraint_violation`: the worst-violated row at a point, and its name;
- :func:`feasibility_scale`: the ``1 + max |rhs|`` tolerances are relative to;
- :func:`verify`: a point is finite and feasible within a backend's tolerance;
- :func:`optimality_error`: the KKT error of a point with a solver's multipliers
  (:func:`stationarity_error`: its stationarity part);
- :func:`check_solution`: both, on a :class:`~taskqp.backends.solution.QPSolution`:
  what :meth:`~taskqp.backends.backend.Backend.solution` runs on every answer;
- :func:`is_feasible`: whether a QP's constraints admit any point at all (by DAQP);
- :func:`trivial_solution`: the answer of a QP with no variables.

Every function takes a :class:`~taskqp.backends.qp.DenseQP` (see
:func:`~taskqp.backends.qp.prepare`), except :func:`is_feasible`, which takes
any :class:`~taskqp.backends.qp.QP`.
"""

from __future__ import annotations

import numpy as np

from .._validation import all_finite
from ..exceptions import InfeasibleError, SolverError
from .errors import failure, where
from .qp import QP, DenseQP, independent_equalities, prepare
from .solution import QPSolution


def _row_scale(M: np.ndarray) -> np.ndarray:
    return np.maximum(1.0, np.sqrt(np.einsum("ij,ij->i", M, M)))


def constraint_violation(qp: DenseQP, x: np.ndarray) -> tuple[float, str]:
    """Largest violation of any constraint at ``x`` and the name of the row that has it.

    Row violations are divided by ``max(1, ‖row‖)``, so that a row multiplied by
    a large factor is not held to a tighter standard than the same row unscaled.
    """
    worst, where = 0.0, ""
    if qp.n_eq:
        r = np.abs(qp.A_eq @ x - qp.b_eq) / _row_scale(qp.A_eq)
        i = int(np.argmax(r))
        if r[i] > worst:
            worst, where = float(r[i]), f"A_eq[{i}]"
    if qp.n_in:
        cx = qp.C @ x
        r = np.maximum(qp.l - cx, cx - qp.u) / _row_scale(qp.C)
        i = int(np.argmax(r))
        if r[i] > worst:
            worst, where = float(r[i]), f"C[{i}]"
    r = np.maximum(qp.lb - x, x - qp.ub)
    if r.size:
        i = int(np.argmax(r))
        if r[i] > worst:
            worst, where = float(r[i]), f"x[{i}]"
    return worst, where


# np.max's Python wrapper costs more than the reduction itself at these sizes.
_largest = np.maximum.reduce


def feasibility_scale(qp: DenseQP) -> float:
    """One plus the largest finite right-hand side in size: tolerances are relative to it."""
    rhs = np.abs(np.concatenate([qp.b_eq, qp.l, qp.u, qp.lb, qp.ub]))
    return 1.0 + float(_largest(np.where(rhs < np.inf, rhs, 0.0), initial=0.0))


def _violation_upper_bound(qp: DenseQP, x: np.ndarray) -> float:
    """Cheap bound on :func:`constraint_violation` (rows not divided by their norms ≥ 1).

    NaN when ``x`` holds NaN or infinity and the QP has any row or bound (it
    propagates through the products and differences; Python's ``max`` would drop it).
    """
    worst = 0.0
    if qp.b_eq.size:
        worst = float(_largest(np.abs(qp.A_eq @ x - qp.b_eq)))
    if qp.l.size:
        cx = qp.C @ x
        rows = float(_largest(np.maximum(qp.l - cx, cx - qp.u)))
        worst = rows if rows > worst or rows != rows else worst
    if qp.has_bounds and x.size:
        box = float(_largest(np.maximum(qp.lb - x, x - qp.ub)))
        worst = box if box > worst or box != box else worst
    return worst


def verify(
    qp: DenseQP, x: np.ndarray | None, tolerance: float, backend: str, level: int | None = None
) -> np.ndarray:
    """Return ``x`` if it is finite and feasible within ``tolerance · feasibility_scale``.

    Raises:
        SolverError: no point, NaN, or a constraint violated beyond the tolerance.
    """
    if x is None or x.shape != (qp.n,):
        raise _no_solution(backend, level)
    rough = _violation_upper_bound(qp, x)
    # The scale is >= 1, so rough <= tolerance passes without computing it; NaN or
    # infinity in x makes rough NaN (or inf) whenever there is a row or a bound.
    if rough <= tolerance and (qp.b_eq.size or qp.l.size or qp.has_bounds or all_finite(x)):
        return x
    if not all_finite(x):
        raise _no_solution(backend, level)
    bound = tolerance * feasibility_scale(qp)
    if rough <= bound:
        return x
    worst, row = constraint_violation(qp, x)
    if worst > bound:
        raise SolverError(
            f"{backend} reported success{where(level)} but its solution violates {row} by "
            f"{worst:.3g} (> tolerance {bound:.3g}); tighten the backend's tolerances or "
            "use an exact backend (taskqp.available_solvers(exact=True))",
            backend=backend,
            status="constraint violation",
            level=level,
        )
    return x


def _no_solution(backend: str, level: int | None) -> SolverError:
    return SolverError(
        f"{backend} returned no finite solution{where(level)}",
        backend=backend,
        status="no solution",
        level=level,
    )


def _gradient_residual(
    qp: DenseQP, x: np.ndarray, y_eq: np.ndarray, z_in: np.ndarray, z_box: np.ndarray | None
) -> np.ndarray:
    grad = qp.H @ x
    grad += qp.g
    if qp.b_eq.size:
        grad += y_eq @ qp.A_eq
    if qp.l.size:
        grad += z_in @ qp.C
    if z_box is not None and z_box.size:
        grad += z_box
    return grad


def _kkt_scale(qp: DenseQP, x: np.ndarray) -> float:
    return 1.0 + float(_largest(np.abs(qp.g), initial=0.0)) * (
        1.0 + float(_largest(np.abs(x), initial=0.0))
    )


def stationarity_error(
    qp: DenseQP, x: np.ndarray, y_eq: np.ndarray, z_in: np.ndarray, z_box: np.ndarray | None
) -> float:
    """``‖Hx + g + A_eqᵀy + Cᵀz + z_box‖∞`` relative to ``1 + ‖g‖∞ (1 + ‖x‖∞)``.

    Zero at an optimum with its multipliers (convention of
    :class:`~taskqp.backends.solution.QPSolution`). A point that is not
    optimal cannot come with multipliers that make it zero unless they also
    break complementarity, which :func:`optimality_error` measures as well.
    """
    grad = _gradient_residual(qp, x, y_eq, z_in, z_box)
    return float(_largest(np.abs(grad), initial=0.0)) / _kkt_scale(qp, x)


def optimality_error(
    qp: DenseQP, x: np.ndarray, y_eq: np.ndarray, z_in: np.ndarray, z_box: np.ndarray | None
) -> float:
    """Largest KKT violation of ``x`` with the solver's multipliers, relative to the data scale.

    Multiplier convention (:class:`~taskqp.backends.solution.QPSolution`'s, also
    ProxQP's and OSQP's): positive on an upper side, negative on a lower side.
    Measures stationarity (:func:`stationarity_error`) and complementarity
    ``max |zᵢ| · (distance of row i to the side its sign picks)``, or ``|zᵢ|``
    when that side is absent (±inf: a multiplier there is dual infeasible). A
    first-order solver can report success with the right residuals yet a
    wrong active set (seen with a warm-started ProxQP); this catches it.
    """
    grad = _gradient_residual(qp, x, y_eq, z_in, z_box)
    comp = 0.0
    if qp.l.size:
        cx = qp.C @ x
        gap = np.where(z_in > 0, qp.u - cx, cx - qp.l)
        comp = float(_largest(np.abs(z_in) * np.where(np.isfinite(gap), np.abs(gap), 1.0)))
    if z_box is not None and z_box.size:
        gap = np.where(z_box > 0, qp.ub - x, x - qp.lb)
        comp = max(
            comp, float(_largest(np.abs(z_box) * np.where(np.isfinite(gap), np.abs(gap), 1.0)))
        )
    return max(float(_largest(np.abs(grad), initial=0.0)), comp) / _kkt_scale(qp, x)


def check_solution(
    qp: DenseQP,
    solution: QPSolution,
    tolerance: float,
    backend: str,
    level: int | None = None,
    exact: bool = False,
    optimality: bool = True,
) -> QPSolution:
    """Return ``solution`` if it passes the checks every backend's answer goes through.

    1. :func:`verify`: ``x`` finite and feasible within the tolerance.
    2. When the solution carries the multipliers of every block of ``qp``:
       :func:`optimality_error` ≤ ``tolerance`` (stationarity and
       complementarity: first-order solvers can stop on a wrong active set
       with small residuals), or, for an ``exact`` (active-set) backend,
       whose multipliers live on its active set by construction,
       :func:`stationarity_error` ≤ ``tolerance`` (a third of the cost: this
       runs on every level QP of a control step). A wrong ``x`` (zeros, say)
       fails it even where it is feasible, as ``x = 0`` is on every level of
       the cascade.

    A backend that reports no multipliers, or a call with ``optimality=False``
    (:attr:`Backend.check_optimality <taskqp.backends.backend.Backend.check_optimality>`),
    is held to step 1 only.

    Raises:
        SolverError: no finite point, a violated constraint, or a KKT error
            above the tolerance.
    """
    verify(qp, solution.x, tolerance, backend, level)
    y_eq, z_in, z_box = solution.y_eq, solution.z_in, solution.z_box
    if not optimality or y_eq is None or z_in is None or (qp.has_bounds and z_box is None):
        return solution
    if exact:
        residual = _gradient_residual(qp, solution.x, y_eq, z_in, z_box)
        # ‖r‖∞ ≤ ‖r‖₂ and the scale is >= 1: one dot product settles the common case.
        if float(residual @ residual) <= tolerance * tolerance:
            return solution
        error = float(_largest(np.abs(residual), initial=0.0)) / _kkt_scale(qp, solution.x)
    else:
        error = optimality_error(qp, solution.x, y_eq, z_in, z_box)
    if not error <= tolerance:
        raise failure(
            backend,
            f"solved but not optimal (KKT error {error:.2g} > tolerance {tolerance:.2g}: "
            "stationarity or complementarity)",
            level,
            hint="tighten the solver's tolerances or use an exact backend "
            "(taskqp.available_solvers(exact=True))",
        )
    return solution


def trivial_solution(qp: DenseQP, backend: str, level: int | None) -> np.ndarray | None:
    """The answer for n = 0 (after checking that constant constraints hold), else None."""
    if qp.n:
        return None
    worst, row = constraint_violation(qp, np.zeros(0))
    if worst > 0.0:
        raise InfeasibleError(
            f"{backend}: the QP has no variables but {row} asks for a nonzero value{where(level)}",
            backend=backend,
            status="empty infeasible",
            level=level,
            conflicting=[row],
        )
    return np.zeros(0)


def is_feasible(qp: QP) -> bool | None:
    """Whether the constraints of ``qp`` admit a point (None if DAQP cannot tell or is missing).

    For backends whose own status does not separate "infeasible" from other
    failures: it solves ``min ½‖x‖²`` under the same constraints with DAQP.
    """
    from . import _daqp_arrays as arrays  # the DAQP layout; DAQP itself may be missing

    solver = arrays.loaded()
    if solver is None:
        return None
    dense = prepare(qp, "daqp")
    if dense.n == 0:
        return bool(
            np.all(np.abs(dense.b_eq) == 0) and np.all(dense.l <= 0) and np.all(dense.u >= 0)
        )
    reduced = independent_equalities(dense)
    if reduced is None:
        return False  # inconsistent equalities
    layout = arrays.to_daqp(reduced)
    _, _, flag, _ = solver.solve(
        np.eye(reduced.n),
        np.zeros(reduced.n),
        layout.A,
        layout.bupper,
        layout.blower,
        layout.sense,
        primal_tol=1e-9,
    )
    if flag == -1:
        return False
    if flag >= 1:
        return True
    return None
