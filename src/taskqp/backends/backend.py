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
from abc import ABC, abstractmethod
from collections.abc import Hashable
from dataclasses import dataclass

import numpy as np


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


class Backend(ABC):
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

    @abstractmethod
    def solve(
        self, qp: QP, slot: Hashable = 0, level: int | None = None, trusted: bool = False
    ) -> np.ndarray:
        """Optimal ``x`` of ``qp``; ``slot`` selects the warm-start workspace.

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

    def reset(self) -> None:  # noqa: B027 - optional hook, stateless backends keep the no-op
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
