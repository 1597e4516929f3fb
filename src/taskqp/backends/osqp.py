"""Native OSQP backend (sparse ADMM, first order, polished).

OSQP takes one constraint matrix ``l ≤ A x ≤ u``: we stack the equality rows
(``l = u = b``), the inequality rows and, when bounds are given, an identity
block for them. Matrices are kept in CSC form with the sparsity pattern of
their nonzeros; on the next solve of the same slot, if dimensions *and*
pattern are unchanged, only the values are updated in place (``Px``, ``Ax``,
``q``, ``l``, ``u``) and the previous primal/dual point warm starts ADMM;
otherwise the slot is set up again.

OSQP runs at ``eps_abs = 1e-7``, ``eps_rel = 0`` with solution polishing: a
polished solution is exact on its active set (that is where accuracy comes
from; asking ADMM itself for 1e-9 made it stall on ill-conditioned level QPs
of a 38-DoF humanoid), an unpolished one is only ADMM accurate. Either way
the returned x is checked against the constraints, and its KKT conditions with
OSQP's multipliers, at :attr:`OsqpBackend.tolerance` before it is returned.
"""

from __future__ import annotations

from collections.abc import Hashable
from typing import Any

import numpy as np

from ..exceptions import UnknownSolverError
from ._quiet import c_stdout_silenced
from ._settings import REAL, check_osqp_values, check_settings, osqp_settings
from .backend import Backend
from .checks import is_feasible, optimality_error
from .errors import failure
from .qp import QP, DenseQP
from .registry import register_backend
from .solution import QPSolution

_INF = 1e30


def _require() -> Any:
    """The ``osqp`` module, imported on first use: it brings scipy.sparse (~0.2 s)."""
    try:
        import osqp
    except ImportError as exc:  # pragma: no cover - osqp is a dependency
        raise UnknownSolverError("backend 'osqp' needs osqp: `pip install osqp`") from exc
    return osqp


def _csc(a: Any) -> Any:
    """``scipy.sparse.csc_matrix(a)`` (scipy comes with osqp)."""
    from scipy import sparse

    return sparse.csc_matrix(a)


# Used when OSQP reports "primal infeasible" on constraints DAQP finds feasible.
_STRICT_CERTIFICATE = {"eps_prim_inf": 1e-12, "max_iter": 100_000}
# ADMM tolerance of the refinement run when polishing fails.
_REFINED_EPS = 1e-9


class _Slot:
    """OSQP solver of one slot and the pattern it was set up with."""

    def __init__(self, key: tuple, solver: Any, P: Any, A: Any) -> None:
        self.key = key
        self.solver = solver
        self.P_indices, self.P_indptr = P.indices.copy(), P.indptr.copy()
        self.A_indices, self.A_indptr = A.indices.copy(), A.indptr.copy()

    def same_pattern(self, key: tuple, P: Any, A: Any) -> bool:
        return (
            key == self.key
            and np.array_equal(P.indptr, self.P_indptr)
            and np.array_equal(P.indices, self.P_indices)
            and np.array_equal(A.indptr, self.A_indptr)
            and np.array_equal(A.indices, self.A_indices)
        )


class OsqpBackend(Backend):
    """OSQP, native, sparse, warm started.

    Args:
        eps_abs: Absolute stopping tolerance of ADMM.
        eps_rel: Relative stopping tolerance of ADMM.
        max_iter: ADMM iteration limit.
        polishing: Polish the ADMM solution on its active set.
        tolerance: Constraint violation accepted on return, relative to
            ``1 + max |rhs|`` (default 1e-6: what OSQP reaches without polishing).
        **settings: Other OSQP settings.

    Raises:
        BackendSettingError: a setting OSQP does not have, or a value of the
            wrong kind (checked here, not at the first solve).
    """

    name = "osqp"
    exact = False

    def __init__(
        self,
        eps_abs: float = 1e-7,
        eps_rel: float = 0.0,
        max_iter: int = 100_000,
        polishing: bool = True,
        tolerance: float = 1e-6,
        **settings: Any,
    ) -> None:
        _require()
        self.settings: dict[str, Any] = {
            "eps_abs": eps_abs,
            "eps_rel": eps_rel,
            "max_iter": max_iter,
            "polishing": polishing,
            "verbose": False,
            **settings,
        }
        check_settings(self.name, self.settings, osqp_settings())
        check_osqp_values(self.name, self.settings)
        check_settings(self.name, {"tolerance": tolerance}, {"tolerance": REAL})
        self.tolerance = tolerance
        self._slots: dict[Hashable, _Slot] = {}

    def reset(self) -> None:
        self._slots.clear()

    def discard(self, slot: Hashable) -> None:
        self._slots.pop(slot, None)

    @staticmethod
    def _matrices(qp: DenseQP) -> tuple[Any, Any, np.ndarray, np.ndarray]:
        P = _csc(np.triu(qp.H))
        blocks = [qp.A_eq, qp.C] + ([np.eye(qp.n)] if qp.has_bounds else [])
        A = _csc(np.vstack(blocks)) if qp.n_eq + qp.n_in or qp.has_bounds else _csc((0, qp.n))
        lower = [qp.b_eq, qp.l] + ([qp.lb] if qp.has_bounds else [])
        upper = [qp.b_eq, qp.u] + ([qp.ub] if qp.has_bounds else [])
        lo = np.clip(np.concatenate(lower), -_INF, _INF)
        hi = np.clip(np.concatenate(upper), -_INF, _INF)
        P.sort_indices()
        A.sort_indices()
        return P, A, lo, hi

    def solve_prepared(
        self, qp: QP, dense: DenseQP, slot: Hashable, level: int | None
    ) -> QPSolution:
        osqp = _require()
        P, A, lo, hi = self._matrices(dense)
        key = dense.dimensions()
        state = self._slots.get(slot)
        result = None
        if state is not None and state.same_pattern(key, P, A):
            solver = state.solver
            solver.update(q=dense.g, l=lo, u=hi, Px=P.data, Ax=A.data if A.nnz else None)
            result = _quiet_solve(solver)
            if result.info.status_val != osqp.SolverStatus.OSQP_SOLVED or not self._optimal(
                dense, result
            ):
                result = None  # only a cold solve's verdict counts
        if result is None:
            solver = osqp.OSQP()
            solver.setup(P, dense.g, A, lo, hi, **self.settings)
            self._slots[slot] = _Slot(key, solver, P, A)
            result = _quiet_solve(solver)
        status = result.info.status_val
        infeasible_status = status in (
            osqp.SolverStatus.OSQP_PRIMAL_INFEASIBLE,
            osqp.SolverStatus.OSQP_PRIMAL_INFEASIBLE_INACCURATE,
        )
        if status != osqp.SolverStatus.OSQP_SOLVED:
            feasible = is_feasible(qp)
            if infeasible_status and feasible:
                # OSQP's infeasibility certificate can be spurious on degenerate rows
                # (sides equal up to rounding): ask again with a stricter certificate.
                solver = osqp.OSQP()
                solver.setup(P, dense.g, A, lo, hi, **{**self.settings, **_STRICT_CERTIFICATE})
                self._slots[slot] = _Slot(key, solver, P, A)
                result = _quiet_solve(solver)
                status = result.info.status_val
        if status != osqp.SolverStatus.OSQP_SOLVED:
            self._slots.pop(slot, None)
            infeasible = feasible is False
            raise failure(
                self.name,
                f"{result.info.status} after {result.info.iter} iterations",
                level,
                infeasible=infeasible,
                hint="" if infeasible else "raise max_iter or use an active-set backend (daqp)",
            )
        # Copies: OSQP may reuse its result buffers in the refinement run below.
        x, y = np.array(result.x, dtype=float), np.array(result.y, dtype=float)
        text, iterations = str(result.info.status), int(result.info.iter)
        if result.info.status_polish != 1 and self.settings["eps_abs"] > _REFINED_EPS:
            refined = self._refine(solver, dense, result)
            if refined is not None:
                x, y = np.array(refined.x, dtype=float), np.array(refined.y, dtype=float)
                text, iterations = f"{refined.info.status} (refined)", int(refined.info.iter)
        # OSQP's y holds the equality rows, the inequality rows, then the identity block
        # of the bounds, each positive on an upper side: the convention of QPSolution.
        k, m = dense.n_eq, dense.n_eq + dense.n_in
        return QPSolution(x, y[:k], y[k:m], y[m:] if dense.has_bounds else None, text, iterations)

    def _refine(self, solver: Any, dense: DenseQP, result: Any) -> Any:
        """Polishing failed: continue ADMM from this point at a tighter tolerance.

        Returns the refined result, or None if the refined run does not
        converge (the first answer then stands, held to :attr:`tolerance` by
        the shared checks).
        """
        osqp = _require()
        solver.update_settings(eps_abs=_REFINED_EPS, max_iter=self.settings["max_iter"])
        solver.warm_start(x=result.x, y=result.y)
        refined = _quiet_solve(solver)
        solver.update_settings(eps_abs=self.settings["eps_abs"])
        if refined.info.status_val == osqp.SolverStatus.OSQP_SOLVED and self._optimal(
            dense, refined
        ):
            return refined
        return None

    def _optimal(self, dense: DenseQP, result: Any) -> bool:
        y = np.asarray(result.y)
        k, m = dense.n_eq, dense.n_eq + dense.n_in
        z_box = y[m:] if dense.has_bounds else None
        error = optimality_error(dense, np.asarray(result.x), y[:k], y[k:m], z_box)
        return error <= self.tolerance


def _quiet_solve(solver: Any) -> Any:
    """``solver.solve`` with OSQP's unconditional C prints kept off standard output."""
    with c_stdout_silenced():
        return solver.solve(raise_error=False)


register_backend(
    OsqpBackend.name,
    OsqpBackend,
    exact=False,
    module="osqp",
    preference=40,
    note="sparse ADMM, polished, warm started",
)
