"""The DAQP backend's recovery ladder: what it tries after DAQP fails on a QP.

With a singular (PSD) Hessian DAQP's proximal iterations can report
"infeasible" for feasible QPs (seen with daqp 0.11 on lexicographic levels),
and dependent equality rows stop it at setup (exitflag -6). :func:`recover`
first asks :func:`~taskqp.backends.checks.is_feasible` for a second opinion on
feasibility, then tries, in order, until a rung's answer passes
:func:`~taskqp.backends.checks.verify`:

1. the equality rows replaced by an orthonormal basis of them, when they are
   dependent but consistent;
2. DAQP's own proximal regularisation made stronger (:data:`RETRY_SETTINGS`);
3. proximal-point iterations on ``H + εI`` (:func:`proximal_point`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ..exceptions import SolverError
from . import _daqp_arrays as daqp_arrays
from .checks import is_feasible, verify
from .errors import failure
from .qp import QP, DenseQP, independent_equalities
from .solution import QPSolution

#: DAQP settings tried, in order, when a solve fails on a feasible QP.
RETRY_SETTINGS: tuple[dict[str, float], ...] = (
    {"eps_prox": -1e-4},
    {"eps_prox": -1e-3},
    {"eps_prox": -1e-4, "primal_tol": 1e-10},
)

#: Proximal-point iterations allowed per ε in :func:`proximal_point`.
PROXIMAL_ITERATIONS = 200


def recover(
    qp: QP,
    dense: DenseQP,
    arrays: daqp_arrays.DaqpArrays,
    flag: int,
    settings: Mapping[str, Any],
    tolerance: float,
    name: str,
    level: int | None,
) -> QPSolution:
    """A solution of ``dense`` after DAQP failed on it with exit flag ``flag``.

    Raises:
        InfeasibleError: DAQP confirms on ``min ½‖x‖²`` that the constraints cannot hold.
        SolverError: the constraints are feasible but every rung failed.
    """
    daqp = daqp_arrays.require()
    if is_feasible(qp) is False:
        raise failure(name, daqp_arrays.status(flag), level, infeasible=True)
    reduced = independent_equalities(dense)
    if reduced is not None and reduced.n_eq < dense.n_eq:
        # Dependent (but consistent) equality rows: solve on a basis of them.
        dense, arrays = reduced, daqp_arrays.to_daqp(reduced)
        x, _, flag2, info = daqp.solve(
            np.ascontiguousarray(dense.H),
            dense.g,
            arrays.A,
            arrays.bupper,
            arrays.blower,
            arrays.sense,
            **settings,
        )
        if flag2 >= 1 and _passes(dense, x, tolerance, name, level):
            return _solution(x, "optimal on a basis of the equality rows", info)
    H = np.ascontiguousarray(dense.H)
    for retry in RETRY_SETTINGS:
        x, _, retry_flag, info = daqp.solve(
            H, dense.g, arrays.A, arrays.bupper, arrays.blower, arrays.sense,
            **{**settings, **retry},
        )  # fmt: skip
        if retry_flag >= 1 and _passes(dense, x, tolerance, name, level):
            return _solution(x, f"optimal with {retry}", info)
    x = proximal_point(dense, arrays, settings)
    if x is not None and _passes(dense, x, tolerance, name, level):
        return QPSolution(x, status="optimal by proximal-point iterations")
    raise failure(
        name,
        daqp_arrays.status(flag),
        level,
        hint="the constraints are feasible but DAQP failed on this QP, also with stronger "
        "proximal regularisation; a singular or very ill-conditioned Hessian is the usual "
        "cause: add damping or use another backend (proxqp, osqp)",
    )


def _passes(dense: DenseQP, x: Any, tolerance: float, name: str, level: int | None) -> bool:
    try:
        verify(dense, np.array(x, dtype=float), tolerance, name, level)
    except SolverError:
        return False
    return True


def _solution(x: Any, status: str, info: Mapping[str, Any]) -> QPSolution:
    # The multipliers of a rung may belong to a rewritten QP (a basis of the
    # equalities): only x is reported.
    return QPSolution(np.array(x, dtype=float), status=status, iterations=info.get("iterations"))


def proximal_point(
    dense: DenseQP, arrays: daqp_arrays.DaqpArrays, settings: Mapping[str, Any]
) -> np.ndarray | None:
    """Proximal-point iterations ``min f(x) + ε/2 ‖x − x_k‖²``, converging to a minimiser of f.

    Each subproblem has the Hessian ``H + εI``, which DAQP handles where an
    ill-conditioned H (diagonal entries from 1e-10 to 1, say) with a
    degenerate vertex made it report "infeasible". ε is tried at 1e-6, 1e-4
    and 1e-2 times ``max(1, max Hᵢᵢ)``; the iterations stop when an iterate
    moves less than 1e-13 (relative), which at a vertex takes two steps.
    Returns None when no ε converges.
    """
    daqp = daqp_arrays.require()
    n = dense.n
    scale = max(1.0, float(np.max(np.diag(dense.H))))
    for factor in (1e-6, 1e-4, 1e-2):
        eps = factor * scale
        model = daqp.Model()
        H = np.ascontiguousarray(dense.H + eps * np.eye(n))
        flag, _ = model.setup(
            H, dense.g.copy(), arrays.A, arrays.bupper, arrays.blower, arrays.sense
        )
        if flag < 0:
            continue
        model.settings = dict(settings)
        x = np.zeros(n)
        for _ in range(PROXIMAL_ITERATIONS):
            model.update(f=dense.g - eps * x)
            x_new, _, flag, _ = model.solve()
            if flag < 1:
                break
            x_new = np.array(x_new, dtype=float)
            step = float(np.max(np.abs(x_new - x)))
            x = x_new
            if step <= 1e-13 * (1.0 + float(np.max(np.abs(x)))):
                return x
    return None
