"""The compiled kernel's dense QP solver as a backend (``solver="kernel"`` for plain QPs).

The kernel's Goldfarb–Idnani dual active-set method (``cpp/kernel/qp.cpp``): exact
to rounding, like quadprog and DAQP, with no warm start (it starts each solve
from the unconstrained minimiser). The lexicographic and weighted formulations
with ``solver=None`` or ``"kernel"`` do not go through this class: they run
whole in the kernel (:mod:`taskqp.formulations.compiled`). This backend serves
plain QPs (``tq.backends.get_backend("kernel").solve(qp)``) and the tests that
hold every backend to the same answers.
"""

from __future__ import annotations

from collections.abc import Hashable
from typing import Any

import numpy as np

from .. import kernel
from .._validation import plain
from ..exceptions import UnsupportedError
from ._settings import INTEGER, REAL, check_settings
from .backend import Backend
from .errors import failure
from .qp import QP, DenseQP
from .registry import register_backend
from .solution import QPSolution

_INFEASIBLE = 1
_NOT_CONVEX = 3


class KernelBackend(Backend):
    """Dense QPs solved by the compiled kernel's dual active-set method.

    Args:
        feasibility_tolerance: A side counts as broken past this distance (per
            unit row norm, relative to ``1 + |side|``); default 1e-11.
        max_iterations: Active-set changes allowed (0: ``50 + 5 (n + rows)``).

    Raises:
        BackendSettingError: any other setting, or a value of the wrong kind.
        UnsupportedError: a value out of range.
    """

    name = kernel.NAME
    exact = True
    tolerance = 1e-9
    check_optimality = False  # exact by construction; see Backend.check_optimality

    def __init__(
        self, feasibility_tolerance: float = 1e-11, max_iterations: int = 0, **unknown: Any
    ) -> None:
        check_settings(
            self.name,
            {"feasibility_tolerance": feasibility_tolerance, "max_iterations": max_iterations}
            | unknown,
            {"feasibility_tolerance": REAL, "max_iterations": INTEGER},
        )
        self._module = kernel.module()
        tol = float(feasibility_tolerance)
        if not np.isfinite(tol) or not 0.0 < tol < 1e-3:
            raise UnsupportedError(
                f"kernel backend: feasibility_tolerance must lie in (0, 1e-3), got {plain(tol)}"
            )
        if int(max_iterations) < 0:
            raise UnsupportedError(
                f"kernel backend: max_iterations must be >= 0, got {plain(max_iterations)}"
            )
        self.settings: dict[str, Any] = {
            "feasibility_tolerance": tol,
            "max_iterations": int(max_iterations),
        }

    def solve_prepared(
        self, qp: QP, dense: DenseQP, slot: Hashable, level: int | None
    ) -> QPSolution:
        lb, ub = (dense.lb, dense.ub) if dense.has_bounds else (_NONE, _NONE)
        status, name, x, y, z, z_box, iterations = self._module.solve_qp(
            dense.H,
            dense.g,
            dense.A_eq,
            dense.b_eq,
            dense.C,
            dense.l,
            dense.u,
            lb,
            ub,
            **self.settings,
        )
        if status != 0:
            hint = "it needs a positive definite Hessian" if status == _NOT_CONVEX else ""
            raise failure(self.name, name, level, infeasible=status == _INFEASIBLE, hint=hint)
        # The kernel's multipliers satisfy H x + g + A_eqᵀ y + Cᵀ z + z_box = 0 (cpp/kernel/qp.hpp).
        return QPSolution(
            np.asarray(x), y, z, z_box if dense.has_bounds else None, name, int(iterations)
        )


_NONE = np.zeros(0)

register_backend(
    kernel.NAME,
    KernelBackend,
    exact=True,
    available=kernel.available,
    preference=10,
    note="default: the whole step in the compiled kernel",
)
