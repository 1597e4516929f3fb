"""Any solver qpsolvers finds installed, by its qpsolvers name (breadth, not speed).

The two-sided rows ``l ≤ C x ≤ u`` become ``G x ≤ h`` rows for each finite
side. Solvers that want sparse matrices get CSC ones. Each solver runs at tight
settings from :data:`TIGHT_SETTINGS` (overridable), and its answer is checked
against the constraints at the tolerance stated in :data:`TOLERANCES`.
qpsolvers reports only "found or not", so when no solution comes back we ask
DAQP whether the constraints are feasible at all, to raise
:class:`~taskqp.exceptions.InfeasibleError` rather than a generic failure.

Warm start: the previous solution of the slot is passed as ``initvals`` (only
solvers that use it benefit; qpsolvers rebuilds the problem on every call).
"""

from __future__ import annotations

import contextlib
import warnings
from collections.abc import Hashable
from typing import Any

import numpy as np

from ..exceptions import UnknownSolverError
from ._quiet import c_stdout_silenced
from ._settings import REAL, check_settings, qpsolvers_settings
from .backend import Backend
from .checks import is_feasible
from .errors import failure
from .hints import PIP_PACKAGES, nearest_names, pip_hint
from .qp import QP, DenseQP
from .solution import QPSolution

#: Active-set solvers: exact to rounding.
EXACT_SOLVERS = frozenset({"quadprog", "daqp", "qpoases"})

#: Solvers that print to standard output from C even when asked not to (silenced).
C_PRINTING_SOLVERS = frozenset({"osqp"})

#: Settings that make each solver as accurate as it can reasonably be.
TIGHT_SETTINGS: dict[str, dict[str, Any]] = {
    "daqp": {"primal_tol": 1e-11},
    "proxqp": {"eps_abs": 1e-10, "eps_rel": 0.0, "max_iter": 10_000},
    "osqp": {"eps_abs": 1e-9, "eps_rel": 0.0, "polishing": True, "max_iter": 100_000},
    "clarabel": {"tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10, "tol_feas": 1e-10},
    "piqp": {"eps_abs": 1e-10, "eps_rel": 1e-10},
    "highs": {"primal_feasibility_tolerance": 1e-9, "dual_feasibility_tolerance": 1e-9},
}

#: Constraint violation accepted on return (relative to ``1 + max |rhs|``), per solver.
TOLERANCES: dict[str, float] = {
    "quadprog": 1e-9,
    "daqp": 1e-9,
    "qpoases": 1e-9,
    "proxqp": 1e-8,
    "osqp": 1e-6,
    "clarabel": 1e-7,
    "piqp": 1e-7,
    "highs": 1e-7,
}
_DEFAULT_TOLERANCE = 1e-5


def _qpsolvers() -> Any:
    """The ``qpsolvers`` module, or None when it is not installed.

    Imported on first use, not with taskqp: it loads scipy.sparse and every
    solver it wraps (a third of a second).
    """
    try:
        import qpsolvers
    except ImportError:  # pragma: no cover - qpsolvers is a dependency
        return None
    return qpsolvers


def installed() -> list[str]:
    """Solver names qpsolvers can use here."""
    qpsolvers = _qpsolvers()
    return [] if qpsolvers is None else sorted(qpsolvers.available_solvers)


def _pinned(lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Rows whose two finite sides coincide to 1e-12 (relative): solved at their midpoint."""
    both = np.isfinite(lower) & np.isfinite(upper)
    gap = np.where(both, upper - lower, np.inf)
    return both & (gap <= 1e-12 * (1.0 + np.abs(np.where(both, upper, 0.0))))


class QpsolversBackend(Backend):
    """One qpsolvers solver behind taskqp's interface.

    Args:
        solver: qpsolvers name (``"quadprog"``, ``"clarabel"``, ...).
        tolerance: Accepted constraint violation; default from :data:`TOLERANCES`.
        **settings: Passed to the solver, over :data:`TIGHT_SETTINGS`. Checked
            by name and kind for daqp, osqp, proxqp and quadprog (which takes
            none); other solvers' settings are passed on unchecked.

    Raises:
        UnknownSolverError: the solver is not installed (lists those that are).
        BackendSettingError: a setting the solver does not take.
    """

    def __init__(self, solver: str, tolerance: float | None = None, **settings: Any) -> None:
        if solver not in installed():
            near = nearest_names(solver, {*installed(), *PIP_PACKAGES})
            raise UnknownSolverError(
                f"qpsolvers solver {solver!r} is not installed{near}; installed: "
                + (", ".join(installed()) or "none (pip install qpsolvers and a solver)")
                + pip_hint(solver.lower())
            )
        self.solver = solver
        self.name = f"qpsolvers:{solver}"
        self.exact = solver in EXACT_SOLVERS
        self.tolerance = (
            TOLERANCES.get(solver, _DEFAULT_TOLERANCE) if tolerance is None else tolerance
        )
        accepted = qpsolvers_settings(solver)
        if accepted is not None:
            check_settings(self.name, settings, accepted)
        if tolerance is not None:
            check_settings(self.name, {"tolerance": tolerance}, {"tolerance": REAL})
        self.settings = {**TIGHT_SETTINGS.get(solver, {}), **settings}
        qpsolvers = _qpsolvers()
        self._sparse = solver in qpsolvers.sparse_solvers and solver not in qpsolvers.dense_solvers
        self._previous: dict[Hashable, np.ndarray] = {}

    def reset(self) -> None:
        self._previous.clear()

    def discard(self, slot: Hashable) -> None:
        self._previous.pop(slot, None)

    def _quiet(self) -> contextlib.AbstractContextManager[None]:
        # OSQP prints "Polishing not needed ..." from C whatever its verbosity
        if self.solver in C_PRINTING_SOLVERS:
            return c_stdout_silenced()
        return contextlib.nullcontext()

    def _problem(self, qp: DenseQP) -> Any:
        # Two-sided rows with l = u (e.g. a joint far past its limit, whose velocity
        # box collapses to one value) become equalities: as the pair C x <= u,
        # -C x <= -l they are dependent at every feasible point and quadprog then
        # reports "no solution". Same for bounds with lb = ub.
        pinned = _pinned(qp.l, qp.u)
        upper = np.isfinite(qp.u) & ~pinned
        lower = np.isfinite(qp.l) & ~pinned
        lb, ub = qp.lb, qp.ub
        fixed = _pinned(lb, ub) if qp.has_bounds else np.zeros(qp.n, dtype=bool)
        A_eq = np.vstack([qp.A_eq, qp.C[pinned], np.eye(qp.n)[fixed]])
        b_eq = np.concatenate(
            [qp.b_eq, 0.5 * (qp.l + qp.u)[pinned], lb[fixed] if fixed.any() else []]
        )
        if fixed.any():
            lb, ub = np.where(fixed, -np.inf, lb), np.where(fixed, np.inf, ub)
        G = np.vstack([qp.C[upper], -qp.C[lower]])
        h = np.concatenate([qp.u[upper], -qp.l[lower]])
        matrices: dict[str, Any] = {
            "P": qp.H,
            "G": G if h.size else None,
            "A": A_eq if b_eq.size else None,
        }
        if self._sparse:
            from scipy import sparse

            matrices = {k: None if v is None else sparse.csc_matrix(v) for k, v in matrices.items()}
        return _qpsolvers().Problem(
            matrices["P"],
            qp.g,
            matrices["G"],
            h if h.size else None,
            matrices["A"],
            b_eq if b_eq.size else None,
            lb if qp.has_bounds else None,
            ub if qp.has_bounds else None,
        )

    def solve_prepared(
        self, qp: QP, dense: DenseQP, slot: Hashable, level: int | None
    ) -> QPSolution:
        if not (dense.n_eq or dense.n_in or dense.has_bounds):
            x = _unconstrained_minimiser(dense)
            if x is not None:
                return QPSolution(x, status="unconstrained minimiser (Cholesky)")
        previous = self._previous.get(slot)
        if previous is not None and previous.size != dense.n:
            previous = None
        messages: list[str] = []
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                with self._quiet():
                    solution = _qpsolvers().solve_problem(
                        self._problem(dense), self.solver, initvals=previous, **self.settings
                    )
            except Exception as exc:  # qpsolvers and solvers raise many types
                self._previous.pop(slot, None)
                raise failure(
                    self.name,
                    f"{type(exc).__name__}: {exc}",
                    level,
                    hint="quadprog needs a positive definite Hessian"
                    if "positive definite" in str(exc)
                    else "",
                ) from exc
            messages = [
                str(w.message)
                for w in caught
                if not issubclass(w.category, DeprecationWarning | PendingDeprecationWarning)
                and "warm-start" not in str(w.message).lower()
                and "converted matrix" not in str(w.message).lower()
            ]
        x = solution.x if solution.found else None
        if x is None:
            self._previous.pop(slot, None)
            feasible = is_feasible(qp)
            status = "; ".join(messages) or "no solution found"
            raise failure(self.name, status, level, infeasible=feasible is False)
        x = np.asarray(x, dtype=float).reshape(-1)
        self._previous[slot] = x  # discard() drops it if the shared checks refuse x
        multipliers = self._multipliers(dense, solution)
        y_eq, z_in, z_box = multipliers if multipliers is not None else (None, None, None)
        return QPSolution(x.copy(), y_eq, z_in, z_box, "found")

    @staticmethod
    def _multipliers(
        dense: DenseQP, solution: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None] | None:
        """The solver's multipliers as ``(y_eq, z_in, z_box)``, or None if it returned none.

        The multipliers are mapped back through :meth:`_problem`'s rewriting:
        ``y`` holds the equalities, then the pinned rows, then the fixed bounds;
        ``z`` the finite upper sides, then the finite lower sides.
        """
        pinned = _pinned(dense.l, dense.u)
        fixed = _pinned(dense.lb, dense.ub) if dense.has_bounds else np.zeros(dense.n, dtype=bool)
        upper = np.isfinite(dense.u) & ~pinned
        lower = np.isfinite(dense.l) & ~pinned
        n_y = dense.n_eq + int(pinned.sum()) + int(fixed.sum())
        k = int(upper.sum())
        if (solution.y is None and n_y) or (solution.z is None and k + int(lower.sum())):
            return None
        if dense.has_bounds and solution.z_box is None:
            return None
        y_all = np.asarray(solution.y, dtype=float).reshape(-1) if n_y else np.zeros(0)
        y = y_all[: dense.n_eq]
        z_in = np.zeros(dense.n_in)
        z_in[pinned] = y_all[dense.n_eq : dense.n_eq + int(pinned.sum())]
        if k + int(lower.sum()):
            z = np.asarray(solution.z, dtype=float).reshape(-1)
            z_in[upper] += z[:k]
            z_in[lower] -= z[k:]
        z_box = None
        if dense.has_bounds:
            z_box = np.asarray(solution.z_box, dtype=float).reshape(-1).copy()
            z_box[fixed] = y_all[dense.n_eq + int(pinned.sum()) :]
        return y, z_in, z_box


def _unconstrained_minimiser(qp: DenseQP) -> np.ndarray | None:
    """``−H⁻¹g`` by Cholesky for a QP with no constraints (None if ``H`` is not definite).

    qpsolvers answers such a QP itself, without the solver, by LSQR; on the
    ill-conditioned Hessians of velocity IK (``JᵀJ`` plus a 1e-9 damping) LSQR
    stops short and qpsolvers then calls the bounded problem unbounded.
    """
    try:
        L = np.linalg.cholesky(qp.H)
    except np.linalg.LinAlgError:
        return None
    y = np.linalg.solve(L, -qp.g)
    return np.linalg.solve(L.T, y)
