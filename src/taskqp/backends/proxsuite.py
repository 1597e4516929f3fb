"""Native ProxQP backend (proxsuite, dense, first-order augmented Lagrangian).

One ``proxqp.dense.QP`` per slot, built with ``init`` once and then given new
data with ``update`` while the slot's dimensions stay the same; each solve
after the first starts from the previous primal and dual result. Bounds on x
use ProxQP's box constraints. ProxQP is run at ``eps_abs = 1e-10`` (no
relative part); its answers are then checked against the constraints at
:attr:`ProxqpBackend.tolerance` before being returned.
"""

from __future__ import annotations

from collections.abc import Hashable
from typing import Any

import numpy as np

from ..exceptions import UnknownSolverError
from ._settings import REAL, check_settings, proxqp_settings
from .backend import Backend
from .checks import is_feasible, optimality_error
from .errors import failure
from .qp import QP, DenseQP
from .registry import register_backend
from .solution import QPSolution

# ProxQP takes ±inf in l/u, but large finite values keep its scaling sane.
_INF = 1e20


def _require() -> Any:
    """``proxsuite.proxqp``, imported on first use (not with taskqp)."""
    try:
        from proxsuite import proxqp
    except ImportError as exc:  # pragma: no cover - proxsuite is a dependency
        raise UnknownSolverError(
            "backend 'proxqp' needs proxsuite: `pip install proxsuite`"
        ) from exc
    return proxqp


class ProxqpBackend(Backend):
    """ProxQP (proxsuite), native, dense.

    Args:
        eps_abs: Absolute stopping tolerance of ProxQP (primal and dual residuals).
        max_iter: Outer (proximal) iteration limit.
        max_iter_in: Inner iteration limit per outer iteration. ProxQP's own
            defaults (10 000 x 1 500) let one degenerate level QP of a Talos
            cascade run for minutes; 200 x 50 bounds a solve to ~0.1 s here
            while the QPs of the benchmarks and tests converge well within it.
            A solve that hits the limit raises SolverError (the lexicographic
            cascade then retries with an exact backend). Raise both for offline use.
        tolerance: Constraint violation accepted on return, relative to
            ``1 + max |rhs|``. Defaults to ``100 · eps_abs`` (at least 1e-8).
        **settings: Other ``proxqp`` settings, by attribute name.

    Raises:
        BackendSettingError: a setting ProxQP does not have, or a value of the
            wrong kind.
    """

    name = "proxqp"
    exact = False

    def __init__(
        self,
        eps_abs: float = 1e-10,
        max_iter: int = 200,
        max_iter_in: int = 50,
        tolerance: float | None = None,
        **settings: Any,
    ) -> None:
        _require()
        check_settings(
            self.name,
            {"eps_abs": eps_abs, "max_iter": max_iter, "max_iter_in": max_iter_in, **settings},
            proxqp_settings(),
        )
        if tolerance is not None:
            check_settings(self.name, {"tolerance": tolerance}, {"tolerance": REAL})
        self.eps_abs = eps_abs
        self.max_iter = max_iter
        self.max_iter_in = max_iter_in
        self.extra = settings
        self.tolerance = max(1e-8, 100 * eps_abs) if tolerance is None else tolerance
        self._work: dict[Hashable, tuple[tuple, Any]] = {}

    def reset(self) -> None:
        self._work.clear()

    def discard(self, slot: Hashable) -> None:
        self._work.pop(slot, None)

    def _configure(self, solver: Any) -> None:
        st = solver.settings
        st.eps_abs = self.eps_abs
        st.eps_rel = 0.0
        st.max_iter = self.max_iter
        st.max_iter_in = self.max_iter_in
        st.verbose = False
        # Residuals alone let ProxQP stop on a wrong active set with a PSD Hessian;
        # the duality gap closes that door.
        st.check_duality_gap = True
        st.eps_duality_gap_abs = self.eps_abs
        st.eps_duality_gap_rel = 0.0
        for key, value in self.extra.items():
            if not hasattr(st, key):
                raise UnknownSolverError(f"proxqp has no setting {key!r}")
            setattr(st, key, value)

    @staticmethod
    def _data(qp: DenseQP) -> dict[str, Any]:
        data: dict[str, Any] = {
            "H": qp.H,
            "g": qp.g,
            "A": qp.A_eq,
            "b": qp.b_eq,
            "C": qp.C,
            "l": np.clip(qp.l, -_INF, _INF),
            "u": np.clip(qp.u, -_INF, _INF),
        }
        if qp.has_bounds:
            data["l_box"] = np.clip(qp.lb, -_INF, _INF)
            data["u_box"] = np.clip(qp.ub, -_INF, _INF)
        return data

    def solve_prepared(
        self, qp: QP, dense: DenseQP, slot: Hashable, level: int | None
    ) -> QPSolution:
        proxqp = _require()
        key = dense.dimensions()
        cached = self._work.get(slot)
        data = self._data(dense)
        status = None
        if cached is not None and cached[0] == key:
            solver = cached[1]
            solver.settings.initial_guess = proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            solver.update(**data)
            solver.solve()
            status = solver.results.info.status
            if status != proxqp.QPSolverOutput.PROXQP_SOLVED or not self._optimal(dense, solver):
                # A warm start far from the new optimum can end in a spurious status
                # (even "primal infeasible"): only a cold solve's verdict counts.
                status = None
        if status is None:
            solver, status = self._cold(dense, data)
            self._work[slot] = (key, solver)
        # ProxQP can call a feasible degenerate QP infeasible, or stop on a wrong active
        # set. Its closest-feasible mode resolved some of those cases, but it does not
        # honour max_iter (a Talos level QP ran 699 060 iterations, 9-18 s): a control
        # loop cannot wait on it. Such QPs are reported as failures below; the
        # lexicographic formulation then retries them with an exact backend.
        if status != proxqp.QPSolverOutput.PROXQP_SOLVED:
            self._work.pop(slot, None)  # never warm start from a failed result
            text = str(status).rsplit(".", 1)[-1]
            infeasible = is_feasible(qp) is False
            raise failure(
                self.name,
                f"{text} after {solver.results.info.iter} iterations",
                level,
                infeasible=infeasible,
                hint="" if infeasible else "raise max_iter or use an active-set backend (daqp)",
            )
        # ProxQP's y (equalities), z (inequality rows, then the box) are positive on an
        # upper side: the convention of QPSolution. Copies: the workspace is reused.
        res = solver.results
        z = np.array(res.z, dtype=float)
        return QPSolution(
            np.array(res.x, dtype=float),
            np.array(res.y, dtype=float),
            z[: dense.n_in],
            z[dense.n_in :] if dense.has_bounds else None,
            str(status).rsplit(".", 1)[-1],
            int(res.info.iter),
        )

    def _cold(self, dense: DenseQP, data: dict[str, Any], **settings: Any) -> tuple[Any, Any]:
        proxqp = _require()
        solver = proxqp.dense.QP(dense.n, dense.n_eq, dense.n_in, dense.has_bounds)
        self._configure(solver)
        for key, value in settings.items():
            setattr(solver.settings, key, value)
        solver.settings.initial_guess = proxqp.InitialGuess.EQUALITY_CONSTRAINED_INITIAL_GUESS
        solver.init(**data)
        solver.solve()
        return solver, solver.results.info.status

    def _optimal(self, dense: DenseQP, solver: Any) -> bool:
        res = solver.results
        z = np.asarray(res.z)
        z_box = z[dense.n_in :] if dense.has_bounds else None
        error = optimality_error(
            dense, np.asarray(res.x), np.asarray(res.y), z[: dense.n_in], z_box
        )
        return error <= self.tolerance


register_backend(
    ProxqpBackend.name,
    ProxqpBackend,
    exact=False,
    module="proxsuite",
    aliases=("proxsuite",),
    preference=30,
    note="dense augmented Lagrangian, warm started",
)
