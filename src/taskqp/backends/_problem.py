"""Checks shared by every backend: input validation before a solve, feasibility after it.

:func:`prepare` turns a :class:`~taskqp.backends.backend.QP` whose blocks may be
``None`` into a :class:`DenseQP` with every block present (empty blocks have zero
rows, missing bound sides are ±inf), and rejects what no solver should see:
mismatched shapes, NaN, a lower side above an upper side. :func:`verify` checks
a solver's answer against the constraints, so that no backend can hand back a
point that violates them by more than its stated tolerance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .._validation import all_finite
from ..exceptions import (
    InfeasibleError,
    InvalidInputError,
    NonFiniteError,
    ShapeError,
    SolverError,
)

if TYPE_CHECKING:
    from .backend import QP


@dataclass
class DenseQP:
    """A QP with every block present (see :class:`~taskqp.backends.backend.QP`).

    ``has_bounds`` is False when neither ``lb`` nor ``ub`` was given (then they
    are all ±inf), so backends can skip a box they would otherwise allocate.
    """

    H: np.ndarray
    g: np.ndarray
    A_eq: np.ndarray
    b_eq: np.ndarray
    C: np.ndarray
    l: np.ndarray
    u: np.ndarray
    lb: np.ndarray
    ub: np.ndarray
    has_bounds: bool

    @property
    def n(self) -> int:
        return int(self.g.size)

    @property
    def n_eq(self) -> int:
        return int(self.b_eq.size)

    @property
    def n_in(self) -> int:
        return int(self.l.size)

    def dimensions(self) -> tuple[int, int, int, bool]:
        """Key deciding whether a workspace built for another QP can be updated in place."""
        return (self.n, self.n_eq, self.n_in, self.has_bounds)


def _where(level: int | None) -> str:
    return "" if level is None else f" at priority level {level}"


def _has_nan(arr: np.ndarray) -> bool:
    total = float(np.add.reduce(arr, axis=None)) if arr.size else 0.0
    return math.isnan(total) and bool(np.isnan(arr).any())


def _matrix(a: object, rows: int | None, n: int, what: str) -> np.ndarray:
    if a is None:
        return np.zeros((0, n))
    arr = a if type(a) is np.ndarray and a.dtype == np.float64 else np.asarray(a, dtype=float)
    if arr.ndim == 1 and arr.size == 0:
        arr = arr.reshape(0, n)
    if arr.ndim != 2 or arr.shape[1] != n or (rows is not None and arr.shape[0] != rows):
        want = f"({rows if rows is not None else 'm'}, {n})"
        raise ShapeError(f"QP block {what} has shape {arr.shape}, expected {want}")
    if not all_finite(arr):
        raise NonFiniteError(f"QP block {what} holds NaN or infinity")
    return arr


def _vector(a: object, size: int, what: str, fill: float, allow_inf: bool) -> np.ndarray:
    if a is None:
        return np.full(size, fill)
    arr = a if type(a) is np.ndarray and a.dtype == np.float64 else np.asarray(a, dtype=float)
    if arr.ndim != 1:
        arr = arr.reshape(-1)
    if arr.size != size:
        raise ShapeError(f"QP vector {what} has {arr.size} entries, expected {size}")
    if _has_nan(arr) if allow_inf else not all_finite(arr):
        bad = np.isnan(arr) if allow_inf else ~np.isfinite(arr)
        kind = "NaN" if allow_inf else "NaN or infinity"
        raise NonFiniteError(f"QP vector {what} holds {kind} at index {int(np.argmax(bad))}")
    return arr


def _empty_blocks(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Read-only ``(zeros((0, n)), zeros(0), full(n, -inf), full(n, inf))``, shared per n."""
    blocks = _EMPTY.get(n)
    if blocks is None:
        blocks = (np.zeros((0, n)), np.zeros(0), np.full(n, -np.inf), np.full(n, np.inf))
        for arr in blocks:
            arr.setflags(write=False)  # shared between calls: nobody may write into them
        _EMPTY[n] = blocks
    return blocks


_EMPTY: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = {}


def _check_crossed(
    lo: np.ndarray, hi: np.ndarray, what: str, backend: str, level: int | None
) -> None:
    if not lo.size or not (lo > hi).any():
        return
    i = int(np.flatnonzero(lo > hi)[0])
    raise InfeasibleError(
        f"{backend}: {what} {i} has lower side {lo[i]:.6g} above upper side "
        f"{hi[i]:.6g}{_where(level)}; no point satisfies it",
        backend=backend,
        status="crossed bounds",
        level=level,
        conflicting=[f"{'C' if what.startswith('ineq') else 'x'}[{i}]"],
    )


def prepare_trusted(qp: QP, backend: str, level: int | None = None) -> DenseQP:
    """Fill the absent blocks of a QP that a formulation built from validated rows.

    Skips what :func:`prepare` checks about the caller's data (shapes, NaN,
    symmetry of H): the formulations assemble their QPs from task rows and
    limit boxes that were checked when they were computed. Crossed sides are
    still refused with :func:`prepare`'s error, since they are a verdict on
    feasibility rather than a check of the input.
    """
    g = qp.g
    n = g.size
    zeros_rows, zeros_vec, minus_inf, plus_inf = _empty_blocks(n)
    A_eq = zeros_rows if qp.A_eq is None else qp.A_eq
    b_eq = zeros_vec if qp.b_eq is None else qp.b_eq
    C = zeros_rows if qp.C is None else qp.C
    if qp.C is None:
        l = u = zeros_vec
    else:
        l = np.full(C.shape[0], -np.inf) if qp.l is None else qp.l
        u = np.full(C.shape[0], np.inf) if qp.u is None else qp.u
        _check_crossed(l, u, "inequality row", backend, level)
    has_bounds = qp.lb is not None or qp.ub is not None
    lb = minus_inf if qp.lb is None else qp.lb
    ub = plus_inf if qp.ub is None else qp.ub
    if has_bounds:
        _check_crossed(lb, ub, "bound on variable", backend, level)
    return DenseQP(qp.H, g, A_eq, b_eq, C, l, u, lb, ub, has_bounds)


def prepare(qp: QP, backend: str, level: int | None = None, trusted: bool = False) -> DenseQP:
    """Validate ``qp`` and fill its absent blocks (``trusted``: see :func:`prepare_trusted`).

    Raises:
        ShapeError: blocks of inconsistent sizes.
        NonFiniteError: NaN anywhere, or infinity outside the bound vectors.
        InfeasibleError: a lower side above its upper side (named by row).
    """
    if trusted:
        return prepare_trusted(qp, backend, level)
    g = np.asarray(qp.g, dtype=float).reshape(-1)
    n = g.size
    if not all_finite(g):
        raise NonFiniteError("QP vector g holds NaN or infinity")
    H = _matrix(qp.H, n, n, "H")
    if n > 1:
        asym = float(np.max(np.abs(H - H.T)))
        if asym > 1e-10 * (1.0 + float(np.max(np.abs(H)))):
            # Solvers read different triangles of H: an asymmetric one means different QPs.
            raise InvalidInputError(
                f"QP Hessian H is not symmetric (max |H − Hᵀ| = {asym:.3g}); pass (H + Hᵀ)/2"
            )
    A_eq = _matrix(qp.A_eq, None, n, "A_eq")
    b_eq = _vector(qp.b_eq, A_eq.shape[0], "b_eq", 0.0, allow_inf=False)
    C = _matrix(qp.C, None, n, "C")
    m = C.shape[0]
    l = _vector(qp.l, m, "l", -np.inf, allow_inf=True)
    u = _vector(qp.u, m, "u", np.inf, allow_inf=True)
    has_bounds = qp.lb is not None or qp.ub is not None
    lb = _vector(qp.lb, n, "lb", -np.inf, allow_inf=True)
    ub = _vector(qp.ub, n, "ub", np.inf, allow_inf=True)
    _check_crossed(l, u, "inequality row", backend, level)
    _check_crossed(lb, ub, "bound on variable", backend, level)
    return DenseQP(H, g, A_eq, b_eq, C, l, u, lb, ub, has_bounds)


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
    """``1 + `` the largest finite right-hand side: tolerances are relative to it."""
    rhs = np.abs(np.concatenate([qp.b_eq, qp.l, qp.u, qp.lb, qp.ub]))
    return 1.0 + float(_largest(np.where(rhs < np.inf, rhs, 0.0), initial=0.0))


def _violation_upper_bound(qp: DenseQP, x: np.ndarray) -> float:
    """Cheap bound on :func:`constraint_violation` (rows not divided by their norms ≥ 1)."""
    worst = 0.0
    if qp.n_eq:
        worst = float(_largest(np.abs(qp.A_eq @ x - qp.b_eq)))
    if qp.n_in:
        cx = qp.C @ x
        worst = max(worst, float(_largest(np.maximum(qp.l - cx, cx - qp.u))))
    if qp.has_bounds and qp.n:
        worst = max(worst, float(_largest(np.maximum(qp.lb - x, x - qp.ub))))
    return worst


def verify(
    qp: DenseQP, x: np.ndarray | None, tolerance: float, backend: str, level: int | None
) -> np.ndarray:
    """Return ``x`` if it is finite and feasible within ``tolerance · feasibility_scale``.

    Raises:
        SolverError: no point, NaN, or a constraint violated beyond the tolerance.
    """
    if x is None or x.shape != (qp.n,) or not np.all(np.isfinite(x)):
        raise SolverError(
            f"{backend} returned no finite solution{_where(level)}",
            backend=backend,
            status="no solution",
            level=level,
        )
    bound = tolerance * feasibility_scale(qp)
    if _violation_upper_bound(qp, x) <= bound:
        return x
    worst, where = constraint_violation(qp, x)
    if worst > bound:
        raise SolverError(
            f"{backend} reported success{_where(level)} but its solution violates {where} by "
            f"{worst:.3g} (> tolerance {bound:.3g}); tighten the backend's tolerances or "
            "use an active-set backend (daqp, quadprog)",
            backend=backend,
            status="constraint violation",
            level=level,
        )
    return x


def optimality_error(
    qp: DenseQP, x: np.ndarray, y_eq: np.ndarray, z_in: np.ndarray, z_box: np.ndarray | None
) -> float:
    """Largest KKT violation of ``x`` with the solver's multipliers, relative to the data scale.

    Multiplier convention (ProxQP's and OSQP's): positive on an upper side,
    negative on a lower side. Measures stationarity ``‖Hx + g + Aᵀy + Cᵀz + z_box‖∞``
    and complementarity ``max |zᵢ| · (distance of row i to the side its sign picks)``.
    A first-order solver can report success with the right residuals yet a
    wrong active set (seen with a warm-started ProxQP); this catches it.
    """
    grad = qp.H @ x + qp.g
    if qp.n_eq:
        grad = grad + qp.A_eq.T @ y_eq
    comp = 0.0
    if qp.n_in:
        grad = grad + qp.C.T @ z_in
        cx = qp.C @ x
        gap = np.where(z_in > 0, qp.u - cx, cx - qp.l)
        comp = float(_largest(np.abs(z_in) * np.where(np.isfinite(gap), np.abs(gap), 0.0)))
    if z_box is not None and z_box.size:
        grad = grad + z_box
        gap = np.where(z_box > 0, qp.ub - x, x - qp.lb)
        comp = max(
            comp, float(_largest(np.abs(z_box) * np.where(np.isfinite(gap), np.abs(gap), 0.0)))
        )
    scale = 1.0 + float(_largest(np.abs(qp.g), initial=0.0)) * (
        1.0 + float(_largest(np.abs(x), initial=0.0))
    )
    return max(float(_largest(np.abs(grad), initial=0.0)), comp) / scale


def failure(
    backend: str, status: str, level: int | None, infeasible: bool = False, hint: str = ""
) -> SolverError:
    """The error a backend raises for a bad status (InfeasibleError if ``infeasible``)."""
    if infeasible:
        return InfeasibleError(
            f"{backend}: the hard constraints and limits cannot all hold{_where(level)} "
            f"(status {status}){'; ' + hint if hint else ''}",
            backend=backend,
            status=status,
            level=level,
        )
    return SolverError(
        f"{backend} did not solve the QP{_where(level)}: status {status}"
        f"{'; ' + hint if hint else ''}",
        backend=backend,
        status=status,
        level=level,
    )


def trivial_solution(qp: DenseQP, backend: str, level: int | None) -> np.ndarray | None:
    """The answer for n = 0 (after checking that constant constraints hold), else None."""
    if qp.n:
        return None
    worst, where = constraint_violation(qp, np.zeros(0))
    if worst > 0.0:
        raise InfeasibleError(
            f"{backend}: the QP has no variables but {where} asks for a nonzero value"
            f"{_where(level)}",
            backend=backend,
            status="empty infeasible",
            level=level,
            conflicting=[where],
        )
    return np.zeros(0)
