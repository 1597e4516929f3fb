"""How a :class:`~taskqp.backends.qp.DenseQP` is laid out for DAQP, and DAQP's exit flags.

Shared by the DAQP backend, its recovery ladder, its hierarchical mode and the
feasibility check of :mod:`taskqp.backends.checks`. Mapping: simple bounds
first (DAQP reads the first ``m - mA`` entries of ``bupper``/``blower`` as
bounds on ``x``), then the equality rows (sense 5), then the inequality rows;
DAQP's infinity is 1e30.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..exceptions import UnknownSolverError
from .qp import DenseQP

try:
    import daqp as _daqp
except ImportError:  # pragma: no cover - daqp is a dependency, kept optional for slim installs
    _daqp = None

INF = 1e30
EQUALITY = 5

#: DAQP exit flags (constants.h of DAQP) as text for messages.
EXITFLAGS = {
    2: "soft optimal",
    1: "optimal",
    -1: "infeasible",
    -2: "cycling",
    -3: "unbounded",
    -4: "iteration limit",
    -5: "nonconvex problem",
    -6: "overdetermined initial active set",
    -7: "time limit",
    -8: "unsupported input",
}


def status(flag: int) -> str:
    """``"infeasible (exitflag -1)"``: a DAQP exit flag for messages."""
    return f"{EXITFLAGS.get(int(flag), 'unknown')} (exitflag {int(flag)})"


def loaded() -> Any:
    """The ``daqp`` module, or None when it is not installed."""
    return _daqp


def require() -> Any:
    """The ``daqp`` module (raises :class:`UnknownSolverError` when it is not installed)."""
    if _daqp is None:
        raise UnknownSolverError("backend 'daqp' needs the daqp package: `pip install daqp`")
    return _daqp


def clip_inf(a: np.ndarray) -> np.ndarray:
    """``a`` with ±inf replaced by DAQP's ±1e30."""
    return np.clip(a, -INF, INF)


@dataclass
class DaqpArrays:
    """The constraint arrays DAQP reads: stacked rows, both sides, and each row's sense."""

    A: np.ndarray
    bupper: np.ndarray
    blower: np.ndarray
    sense: np.ndarray


def to_daqp(qp: DenseQP) -> DaqpArrays:
    """Fresh DAQP arrays for ``qp`` (``sense`` all zeros: no warm-start active set)."""
    A = (
        np.ascontiguousarray(np.vstack([qp.A_eq, qp.C]))
        if qp.n_eq + qp.n_in
        else np.zeros((0, qp.n))
    )
    box_u = qp.ub if qp.has_bounds else np.zeros(0)
    box_l = qp.lb if qp.has_bounds else np.zeros(0)
    # Both sides in one buffer, so that refresh_daqp clips them in one pass.
    sides = clip_inf(np.concatenate([box_u, qp.b_eq, qp.u, box_l, qp.b_eq, qp.l]))
    m = sides.size // 2
    sense = np.zeros(m, dtype=np.intc)
    sense[box_u.size : box_u.size + qp.n_eq] = EQUALITY
    return DaqpArrays(A, sides[:m], sides[m:], sense)


def refresh_daqp(qp: DenseQP, arrays: DaqpArrays) -> None:
    """Write ``qp`` into the arrays :func:`to_daqp` built for a QP of the same dimensions.

    The slot's DAQP model reads these very buffers, and ``sense`` (which
    holds DAQP's warm-start active set) is left alone.
    """
    nb = qp.n if qp.has_bounds else 0
    ne = qp.n_eq
    bu, bl = arrays.bupper, arrays.blower
    if ne:
        np.copyto(arrays.A[:ne], qp.A_eq)
        bu[nb : nb + ne] = qp.b_eq
        bl[nb : nb + ne] = qp.b_eq
    if qp.n_in:
        np.copyto(arrays.A[ne:], qp.C)
        bu[nb + ne :] = qp.u
        bl[nb + ne :] = qp.l
    if nb:
        bu[:nb] = qp.ub
        bl[:nb] = qp.lb
    # What clip_inf does, without np.clip's Python-level overhead; `bu` and `bl` are
    # the two halves of one buffer (to_daqp), clipped together.
    both = bu.base if bu.base is not None and bu.base is bl.base else None
    for side in (bu, bl) if both is None else (both,):
        np.minimum(side, INF, out=side)
        np.maximum(side, -INF, out=side)
