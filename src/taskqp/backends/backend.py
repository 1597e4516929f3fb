"""The one interface every QP backend implements.

A backend solves dense problems of the form

    minimise    ½ xᵀ H x + gᵀ x
    subject to  A_eq x = b_eq
                l ≤ C x ≤ u          (±inf for a missing side)
                lb ≤ x ≤ ub          (±inf for a missing side)

and keeps a workspace per ``slot`` (e.g. one per priority level) so that the
next call with the same slot can update in place and warm start. A backend
that does not reach an optimal solution within its tolerance raises
:class:`~taskqp.exceptions.SolverError` (or :class:`~taskqp.exceptions.InfeasibleError`);
it never returns a half-solved ``x``.
"""

from __future__ import annotations

import inspect
from collections.abc import Hashable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from . import _problem

if TYPE_CHECKING:
    from ._problem import DenseQP


@dataclass
class QP:
    """A dense QP; None for an absent block."""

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


class Backend:
    """A QP solver adapter.

    Attributes:
        name: Name used by ``solver=...``.
        exact: True for active-set solvers (results exact to rounding), False
            for first-order ones (results within :attr:`tolerance`).
        tolerance: Primal feasibility / optimality tolerance the backend is run at.
    """

    name: str = ""
    exact: bool = True
    tolerance: float = 1e-9

    def solve(
        self, qp: QP, slot: Hashable = 0, level: int | None = None, trusted: bool = False
    ) -> np.ndarray:
        """Optimal ``x`` of ``qp``; ``slot`` selects the warm-start workspace.

        Checks the problem, answers the trivial ones (no variables, nothing but
        bounds on a zero Hessian...) and hands the rest to :meth:`solve_prepared`.

        ``trusted=True`` is for formulations that assembled ``qp`` from rows
        and limits already checked: the backend then skips re-validating
        shapes, NaN and the symmetry of ``H`` (crossed bounds, the solver's
        status and the feasibility of the returned ``x`` are still checked).
        Every block must then be a float64 numpy array of the right shape, or
        None; anything else is undefined behaviour.

        Raises:
            SolverError: not converged / failed (message names backend, status, level).
            InfeasibleError: the constraints cannot hold.
        """
        dense = _problem.prepare(qp, self.name, level, trusted)
        trivial = _problem.trivial_solution(dense, self.name, level)
        if trivial is not None:
            return trivial
        return self.solve_prepared(qp, dense, slot, level)

    def solve_prepared(
        self, qp: QP, dense: DenseQP, slot: Hashable, level: int | None
    ) -> np.ndarray:
        """Solve a checked, non-trivial problem (``dense`` is ``qp`` in normal form).

        Each backend implements this; a backend written against the older
        interface may override :meth:`solve` instead.
        """
        raise NotImplementedError(
            f"{type(self).__name__} implements neither solve nor solve_prepared"
        )

    def reset(self) -> None:
        """Forget every workspace and warm start."""


def trusted_kwargs(backend: Backend) -> dict[str, bool]:
    """``trusted=True`` for backends that take it: the formulation built the QP from checked rows.

    A user's own :class:`~taskqp.backends.backend.Backend` written against the
    older signature is called without it.
    """
    flag = _TRUSTS.get(type(backend))
    if flag is None:
        flag = "trusted" in inspect.signature(backend.solve).parameters
        _TRUSTS[type(backend)] = flag
    return {"trusted": True} if flag else {}


_TRUSTS: dict[type, bool] = {}
