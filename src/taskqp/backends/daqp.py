"""Native DAQP backend (dense dual active set, exact to rounding).

One ``daqp.Model`` per slot: set up once, then updated in place (H, f, A and
the bounds) while the dimensions of that slot stay the same; the previous
active set is kept as a warm start. If a warm-started solve fails, the slot is
rebuilt and solved cold once; if that fails too, the recovery ladder of
:mod:`taskqp.backends.daqp_recovery` runs before any error is raised. The
layout of the arrays DAQP reads is in :mod:`taskqp.backends._daqp_arrays`;
singular (PSD) Hessians are handled by DAQP's automatic proximal
regularisation. DAQP normalises every constraint row, so scaling a row does
not weight it.

DAQP's hierarchical mode (:func:`solve_hierarchy_daqp`, :class:`HierarchyLevel`,
:func:`equalize_rows`) lives in :mod:`taskqp.backends.daqp_hierarchy` and is
importable from here too.
"""

from __future__ import annotations

from collections.abc import Hashable
from typing import Any

import numpy as np

from . import _daqp_arrays as daqp_arrays
from ._daqp_arrays import EXITFLAGS, DaqpArrays
from ._settings import DAQP_RENAMED, check_settings, daqp_settings
from .backend import Backend
from .checks import is_feasible
from .daqp_hierarchy import HierarchyLevel, equalize_rows, solve_hierarchy_daqp
from .daqp_recovery import recover
from .qp import QP, DenseQP, independent_equalities
from .registry import register_backend
from .solution import QPSolution


class DaqpBackend(Backend):
    """DAQP, native, dense, exact.

    Args:
        primal_tol: DAQP's primal feasibility tolerance (its default, 1e-6, lets
            inactive constraints be violated by that much; we run tighter).
        iter_limit: Iteration limit per solve.
        **settings: Other DAQP settings (``dual_tol``, ``eps_prox``, ...).

    Raises:
        BackendSettingError: a setting DAQP does not have (``max_iter`` is
            ``iter_limit`` here), or a value of the wrong kind.
    """

    name = "daqp"
    exact = True
    check_optimality = False  # exact by construction; see Backend.check_optimality

    def __init__(self, primal_tol: float = 1e-9, iter_limit: int = 10_000, **settings: Any):
        daqp_arrays.require()
        self.settings: dict[str, Any] = {
            "primal_tol": primal_tol,
            "iter_limit": iter_limit,
            **settings,
        }
        check_settings(self.name, self.settings, daqp_settings(), DAQP_RENAMED)
        # Feasibility after the solve is checked at this level, relative to 1 + |rhs|.
        self.tolerance = max(1e-9, 10 * primal_tol)
        # slot -> (dimensions, daqp.Model, the arrays the model reads)
        self._models: dict[Hashable, tuple[tuple, Any, DaqpArrays]] = {}

    def reset(self) -> None:
        self._models.clear()

    def discard(self, slot: Hashable) -> None:
        self._models.pop(slot, None)

    def _setup(self, slot: Hashable, key: tuple, qp: DenseQP, arrays: DaqpArrays) -> Any:
        model = daqp_arrays.require().Model()
        flag, _ = model.setup(
            np.ascontiguousarray(qp.H), qp.g, arrays.A, arrays.bupper, arrays.blower, arrays.sense
        )
        if flag < 0:
            self._models.pop(slot, None)
            return flag
        model.settings = dict(self.settings)
        self._models[slot] = (key, model, arrays)
        return model

    def solve_prepared(
        self, qp: QP, dense: DenseQP, slot: Hashable, level: int | None
    ) -> QPSolution:
        key = dense.dimensions()
        cached = self._models.get(slot)
        flag = None
        if cached is not None and cached[0] == key:
            model, arrays = cached[1], cached[2]
            daqp_arrays.refresh_daqp(dense, arrays)
            model.update(
                H=np.ascontiguousarray(dense.H),
                f=dense.g,
                A=arrays.A if arrays.A.shape[0] else None,
                bupper=arrays.bupper if arrays.bupper.size else None,
                blower=arrays.blower if arrays.blower.size else None,
            )
            x, _, flag, info = model.solve()
            if flag < 1:  # the warm start may have led DAQP astray: retry cold once
                flag = None
                arrays = daqp_arrays.to_daqp(
                    dense
                )  # a fresh `sense`: DAQP keeps its active set there
        else:
            arrays = daqp_arrays.to_daqp(dense)
        if flag is None:
            model = self._setup(slot, key, dense, arrays)
            if isinstance(model, (int, np.integer)):  # setup rejected (e.g. -6)
                return self._recover(qp, dense, arrays, int(model), level)
            x, _, flag, info = model.solve()
        if flag < 1:
            self._models.pop(slot, None)
            return self._recover(qp, dense, arrays, int(flag), level)
        # DAQP's multipliers: the bounds first, then the equality rows, then the
        # inequality rows, positive on an upper side (the convention of QPSolution).
        lam = info["lam"]
        nb = dense.n if dense.has_bounds else 0
        ne = nb + dense.n_eq
        return QPSolution(
            np.array(x, dtype=float),
            lam[nb:ne],
            lam[ne:],
            lam[:nb] if nb else None,
            EXITFLAGS[1] if flag == 1 else EXITFLAGS.get(int(flag), "optimal"),
            info["iterations"],
        )

    def _recover(
        self, qp: QP, dense: DenseQP, arrays: DaqpArrays, flag: int, level: int | None
    ) -> QPSolution:
        return recover(qp, dense, arrays, flag, self.settings, self.tolerance, self.name, level)


register_backend(
    DaqpBackend.name,
    DaqpBackend,
    exact=True,
    module="daqp",
    preference=20,
    note="dense dual active set; the default Python backend",
)

__all__ = [
    "DaqpBackend",
    "HierarchyLevel",
    "equalize_rows",
    "independent_equalities",
    "is_feasible",
    "solve_hierarchy_daqp",
]
