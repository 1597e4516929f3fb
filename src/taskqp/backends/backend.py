"""The one interface every QP backend implements.

A backend solves dense problems of the form (:class:`~taskqp.backends.qp.QP`)::

    minimise    ½ xᵀ H x + gᵀ x
    subject to  A_eq x = b_eq
                l ≤ C x ≤ u          (±inf for a missing side)
                lb ≤ x ≤ ub          (±inf for a missing side)

and keeps a workspace per ``slot`` (e.g. one per priority level) so that the
next call with the same slot can update in place and warm start.

A backend implements one method, :meth:`Backend.solve_prepared`, which gets
the checked problem in normal form and returns a
:class:`~taskqp.backends.solution.QPSolution`. :meth:`Backend.solution`
wraps it for every backend alike: it checks the input, answers the trivial
QPs, and checks the answer (:func:`~taskqp.backends.checks.check_solution`:
feasibility within :attr:`Backend.tolerance` and, for backends that report
multipliers, the KKT conditions) before anyone sees it. A backend that
does not reach an optimal solution raises
:class:`~taskqp.exceptions.SolverError` (or
:class:`~taskqp.exceptions.InfeasibleError`); no backend can return a
half-solved ``x``.
"""

from __future__ import annotations

import inspect
from collections.abc import Hashable
from typing import Any

import numpy as np

from ..exceptions import SolverError
from .checks import check_solution, trivial_solution
from .qp import QP, DenseQP, prepare
from .solution import QPSolution


class Backend:
    """A QP solver adapter.

    Subclasses set :attr:`name`, :attr:`exact` and :attr:`tolerance` and
    implement :meth:`solve_prepared`; those that keep warm-start state per slot
    also implement :meth:`reset` and :meth:`discard`.

    Attributes:
        name: Name used by ``solver=...``.
        exact: True for active-set solvers (results exact to rounding), False
            for first-order ones (results within :attr:`tolerance`).
        tolerance: Primal feasibility / optimality tolerance the backend is run
            at, relative to ``1 + max |finite rhs|``.
    """

    name: str = ""
    exact: bool = True
    tolerance: float = 1e-9
    #: Hold answers that carry multipliers to the KKT conditions too (see
    #: :func:`~taskqp.backends.checks.check_solution`); feasibility is always checked.
    #: The built-in active-set backends of the control loop (daqp, kernel) set it False:
    #: their x solves the KKT system of their active set by construction, and the test
    #: costs ≈ 3 µs per level QP, ≈ 5 % of a Talos cascade step.
    check_optimality: bool = True

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if cls.solve_prepared is Backend.solve_prepared and cls.solve is Backend.solve:
            from ..exceptions import BackendDefinitionError

            raise BackendDefinitionError(
                f"backend class {cls.__name__} implements neither solve_prepared (the "
                "interface: return a QPSolution for a checked DenseQP) nor solve"
            )

    def solution(
        self, qp: QP, slot: Hashable = 0, level: int | None = None, trusted: bool = False
    ) -> QPSolution:
        """The checked solution of ``qp``: x, multipliers, status, iterations.

        Checks the problem, answers the trivial ones (no variables), hands the
        rest to :meth:`solve_prepared` and holds its answer to
        :func:`~taskqp.backends.checks.check_solution`. A rejected answer also
        :meth:`discard` s the slot, so that nothing warm starts from it.

        ``trusted=True`` is for formulations that assembled ``qp`` from rows
        and limits already checked: the backend then skips re-validating
        shapes, NaN and the symmetry of ``H`` (crossed bounds, the solver's
        status and the answer are still checked). Every block must then be a
        float64 numpy array of the right shape, or None; anything else is
        undefined behaviour.

        Raises:
            SolverError: not converged / failed / an answer that fails the checks
                (message names backend, status, level).
            InfeasibleError: the constraints cannot hold.
        """
        dense = prepare(qp, self.name, level, trusted)
        trivial = trivial_solution(dense, self.name, level)
        if trivial is not None:
            return QPSolution(trivial, status="no variables")
        answer = self.solve_prepared(qp, dense, slot, level)
        if type(answer) is not QPSolution:  # a backend written against the bare-x interface
            answer = QPSolution(np.asarray(answer, dtype=float).reshape(-1))
        try:
            return check_solution(
                dense, answer, self.tolerance, self.name, level, self.exact, self.check_optimality
            )
        except SolverError:
            self.discard(slot)
            raise

    def solve(
        self, qp: QP, slot: Hashable = 0, level: int | None = None, trusted: bool = False
    ) -> np.ndarray:
        """Optimal ``x`` of ``qp``; ``slot`` selects the warm-start workspace.

        The ``x`` of :meth:`solution` (same arguments, same checks, same errors).
        """
        return self.solution(qp, slot, level, trusted).x

    def solve_prepared(
        self, qp: QP, dense: DenseQP, slot: Hashable, level: int | None
    ) -> QPSolution:
        """Solve a checked problem with at least one variable: the one method a backend writes.

        Args:
            qp: The problem as the caller gave it.
            dense: The same problem in normal form (every block present).
            slot: Key of the warm-start workspace to use and update.
            level: Priority level, for messages (None outside a cascade).

        Returns:
            The solver's answer; :meth:`solution` checks it. (A bare ``x`` array
            is accepted too, from backends written before :class:`QPSolution`.)

        Raises:
            SolverError: the solver failed (use :func:`~taskqp.backends.errors.failure`).
        """
        raise NotImplementedError(
            f"{type(self).__name__} implements neither solve nor solve_prepared"
        )

    def reset(self) -> None:
        """Forget every workspace and warm start."""

    def discard(self, slot: Hashable) -> None:
        """Forget the warm start of ``slot`` (its last answer was rejected)."""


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
