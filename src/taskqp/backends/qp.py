"""The QP every backend solves, and its normal form.

:class:`QP` is the problem as a caller writes it (``None`` for an absent
block). :func:`prepare` checks it and returns a :class:`DenseQP`: the same QP
with every block present (absent blocks have zero rows, missing bound sides
are ±inf), which is what :meth:`~taskqp.backends.backend.Backend.solve_prepared`
receives. A :class:`DenseQP` is a :class:`QP`, so it can be passed back to any
function or backend that takes one. :func:`prepare` rejects what no solver
should see: mismatched shapes, NaN, a lower side above an upper side.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._validation import all_finite, first_crossed
from ..exceptions import InfeasibleError, InvalidInputError, NonFiniteError, ShapeError


@dataclass
class QP:
    """A dense QP; None for an absent block.

    ``minimise ½ xᵀHx + gᵀx`` subject to ``A_eq x = b_eq``, ``l ≤ C x ≤ u``
    and ``lb ≤ x ≤ ub`` (±inf for a missing side of a row or a bound).
    """

    H: np.ndarray
    g: np.ndarray
    A_eq: np.ndarray | None = None
    b_eq: np.ndarray | None = None
    C: np.ndarray | None = None
    l: np.ndarray | None = None
    u: np.ndarray | None = None
    lb: np.ndarray | None = None
    ub: np.ndarray | None = None

    @property
    def n(self) -> int:
        """Number of variables."""
        return int(self.g.size)


class DenseQP(QP):
    """A :class:`QP` in normal form: every block present, as :func:`prepare` returns it.

    ``has_bounds`` is False when neither ``lb`` nor ``ub`` was given (then they
    are all ±inf), so backends can skip a box they would otherwise allocate.
    """

    # The fields of QP, none of them optional here (not a dataclass: its generated
    # __init__ would keep QP's None defaults, and has_bounds could not follow them).
    A_eq: np.ndarray
    b_eq: np.ndarray
    C: np.ndarray
    l: np.ndarray
    u: np.ndarray
    lb: np.ndarray
    ub: np.ndarray
    has_bounds: bool

    def __init__(
        self,
        H: np.ndarray,
        g: np.ndarray,
        A_eq: np.ndarray,
        b_eq: np.ndarray,
        C: np.ndarray,
        l: np.ndarray,
        u: np.ndarray,
        lb: np.ndarray,
        ub: np.ndarray,
        has_bounds: bool,
    ) -> None:
        self.H, self.g, self.A_eq, self.b_eq = H, g, A_eq, b_eq
        self.C, self.l, self.u, self.lb, self.ub = C, l, u, lb, ub
        self.has_bounds = has_bounds

    @property
    def n_eq(self) -> int:
        """Number of equality rows."""
        return int(self.b_eq.size)

    @property
    def n_in(self) -> int:
        """Number of two-sided inequality rows."""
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
    i = first_crossed(lo, hi)
    if i is None:
        return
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


def independent_equalities(qp: DenseQP, rcond: float = 1e-10) -> DenseQP | None:
    """``qp`` with ``A_eq x = b_eq`` replaced by an orthonormal basis of its rows.

    Active-set solvers (DAQP: exitflag -6) stop when equality rows are linearly
    dependent. If they are consistent (``b_eq`` in the range of ``A_eq`` up to
    rounding) the basis ``(U_rᵀA_eq) x = U_rᵀ b_eq`` describes the same set;
    returns None when they are inconsistent (the QP is infeasible).
    """
    if qp.n_eq == 0:
        return qp
    U, S, _ = np.linalg.svd(qp.A_eq, full_matrices=False)
    keep = S > rcond * max(1.0, float(S[0]))
    basis = U[:, keep]
    rows, rhs = basis.T @ qp.A_eq, basis.T @ qp.b_eq
    gap = float(np.max(np.abs(basis @ rhs - qp.b_eq)))
    if gap > 1e-9 * (1.0 + float(np.max(np.abs(qp.b_eq)))):
        return None
    return DenseQP(qp.H, qp.g, rows, rhs, qp.C, qp.l, qp.u, qp.lb, qp.ub, qp.has_bounds)
