"""Solving one level QP of the cascade, with retries when it is known to be feasible.

Each level QP of the lexicographic cascade has a point known to keep every
side: ``x = 0`` (the velocity the levels above reached), with the slacks its
rows need at ``v*`` on an inequality level. A backend that still fails has met
a degenerate vertex (bounds made active above meet at ``v*`` in more rows than
there are variables, some nearly parallel), where dual active-set solvers may
call a feasible QP infeasible, or has run out of iterations or accuracy
(first-order solvers). :class:`LevelSolver` then retries:

1. the same backend with every side widened by 1e-12 of ``1 + max |v*|``,
   which removes exact degeneracy far below any tolerance;
2. the exact backends installed here, in the registry's preference order
   (:func:`taskqp.backends.fallback_backends`: the compiled kernel, which has
   its own degenerate-vertex retries, then DAQP, then qpsolvers' active-set
   solvers such as quadprog), on the widened QP. Their answer passes the same
   final checks, and each takeover is recorded for ``last_result.fallback``.

A QP with no rows at all is always feasible and goes straight to step 2. A QP
that the known point does not satisfy (a bound the robot already breaks, or a
real conflict) is not retried: its error goes to the caller.

When every backend fails on a QP that the known point keeps (rows of wildly
different scales can make all of them see conflicts that rounding made), the
known point is the answer: the level keeps the velocity the levels above
reached, which keeps every limit and hard row. That is reported
(``kept_known``, the level's report ``unsolved``, ``last_result.fallback``)
instead of an :class:`~taskqp.exceptions.InfeasibleError` no velocity deserves.
"""

from __future__ import annotations

from collections.abc import Hashable
from typing import Any

import numpy as np

from ..backends.backend import Backend
from ..backends.backend import trusted_kwargs as _trusted
from ..backends.qp import QP
from ..exceptions import SolverError
from .cascade_state import CascadeState
from .level_constraints import row_norms, row_slop

#: μ of the level QPs: weight of the directions a level leaves free, relative to σ_max².
DEFAULT_REGULARIZATION = 1e-10


class LevelSolver:
    """One backend solving the cascade's level QPs, and the exact backends that stand in.

    Attributes:
        backend: The backend chosen by the user.
        taken_over: What the fallbacks solved since :meth:`start_step`
            (``"level 3: kernel (no solution found)"``...).
        fallback_solves: Level QPs a fallback solved, over this solver's life.
    """

    def __init__(self, backend: Backend, mu: float) -> None:
        self.backend = backend
        self.mu = mu
        self.taken_over: list[str] = []
        self.fallback_solves = 0
        #: The last :meth:`solve` returned its known point (no backend solved the QP).
        self.kept_known = False
        self._fallbacks: list[Backend] | None = None

    def start_step(self) -> None:
        self.taken_over = []

    def solve(
        self,
        qp: QP,
        slot: Hashable,
        level: int | None,
        known: np.ndarray,
        state: CascadeState,
        may_keep_known: bool = True,
    ) -> np.ndarray:
        """``qp``'s solution; ``known`` keeps every side of it up to rounding (see above).

        ``may_keep_known=False``: never answer with ``known`` (the hard level, where its
        nonzero slacks would read as a conflict); the first failure is raised instead.
        """
        self.kept_known = False
        try:
            return self.backend.solve(qp, slot=slot, level=level, **_trusted(self.backend))
        except SolverError as first:
            if qp.C is not None and qp.l is not None and qp.u is not None:
                slop = row_slop(state, row_norms(qp.C), self.backend.tolerance)
                if not _keeps(qp, known, slop):
                    raise
                widen = 1e-12 * state.scale
                qp.l, qp.u = qp.l - widen, qp.u + widen
                try:
                    return self.backend.solve(
                        qp, slot=(slot, "widened"), level=level, **_trusted(self.backend)
                    )
                except SolverError:
                    pass
            if self.mu == 0.0:  # exact backends want a definite Hessian
                qp.H = _regularized(qp.H)
            for other in self.fallbacks():
                try:
                    x = other.solve(qp, slot=(slot, "fallback"), level=level, **_trusted(other))
                except SolverError:
                    continue
                self.fallback_solves += 1
                where = "the minimum-norm step" if level is None else f"level {level}"
                self.taken_over.append(f"{where}: {other.name} ({first.status or first})")
                return x
            # Rows of very different scales give the level's (diagonal) Hessian a spread
            # past 1e20, where every dual active-set method meets dependence that rounding
            # made: once more with the curvatures below 1e-12 of the largest raised to it
            # (what they weigh is below rounding at the level's scale).
            where = "the minimum-norm step" if level is None else f"level {level}"
            compressed = _compressed(qp.H)
            if compressed is not None:
                qp.H = compressed
                for other in [self.backend, *self.fallbacks()]:
                    try:
                        x = other.solve(
                            qp, slot=(slot, "compressed"), level=level, **_trusted(other)
                        )
                    except SolverError:
                        continue
                    self.fallback_solves += 1
                    self.taken_over.append(
                        f"{where}: {other.name}, curvatures compressed ({first.status or first})"
                    )
                    return x
            # Here `known` keeps every side (checked above, or the QP has no rows).
            if not may_keep_known:
                raise first from None
            self.taken_over.append(
                f"{where}: no backend solved its QP ({first.status or first}); it keeps "
                "the velocity of the levels above, which holds every limit and hard row"
            )
            self.kept_known = True
            return known.copy()

    def fallbacks(self) -> list[Any]:
        """The installed exact backends other than the chosen one, most preferred first."""
        from ..backends import fallback_backends, get_backend

        if self._fallbacks is None:
            self._fallbacks = [get_backend(n) for n in fallback_backends(self.backend.name)]
        return self._fallbacks


def _regularized(H: np.ndarray) -> np.ndarray:
    """``H`` with its diagonal raised to :data:`DEFAULT_REGULARIZATION` (relative to its largest).

    The cascade's level QPs have a diagonal Hessian; with ``regularization=0``
    the free directions have zero curvature, which an exact dual active-set
    backend cannot factor.
    """
    H = H.copy()
    diag = H.diagonal()
    floor = DEFAULT_REGULARIZATION * max(1.0, float(np.max(diag, initial=0.0)))
    H.flat[:: H.shape[0] + 1] = np.maximum(diag, floor)
    return H


def _compressed(H: np.ndarray) -> np.ndarray | None:
    """``H`` with its diagonal raised to 1e-12 of its largest entry (None if already so).

    The level QPs' Hessians are diagonal; this bounds their spread to 1e12.
    """
    diag = H.diagonal()
    if not diag.size:
        return None
    floor = 1e-12 * float(np.max(diag))
    if not np.any(diag < floor):
        return None
    H = H.copy()
    H.flat[:: H.shape[0] + 1] = np.maximum(diag, floor)
    return H


def _keeps(qp: QP, x: np.ndarray, slop: np.ndarray) -> bool:
    """Whether ``x`` keeps every side of ``qp``'s rows up to ``slop`` (per row)."""
    assert qp.C is not None and qp.l is not None and qp.u is not None
    Cx = qp.C @ x
    return not (np.any(Cx < qp.l - slop) or np.any(Cx > qp.u + slop))
