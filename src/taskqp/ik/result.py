"""What an IK solve returns: the configuration, whether it converged, and why it stopped."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from enum import Enum

import numpy as np


class StopReason(str, Enum):
    """Why :func:`taskqp.ik.solve` stopped (the value is a short, stable text)."""

    #: Every goal task is within its tolerance.
    CONVERGED = "converged"
    #: The iteration budget ran out before convergence.
    MAX_ITERATIONS = "max_iterations"
    #: Progress stalled (or a joint sat at a limit) and no restart was left.
    STALLED = "stalled"
    #: The velocity solver failed (e.g. infeasible hard constraints) and no restart was left.
    SOLVER_FAILED = "solver_failed"

    def __str__(self) -> str:
        return self.value


@dataclass(frozen=True)
class TaskError:
    """One measured error of a goal task at the returned configuration.

    Attributes:
        task: The task's name.
        quantity: ``"position"``, ``"orientation"``, ``"box violation"`` or ``"error"``.
        value: The error's magnitude (``unit``), >= 0.
        unit: ``"m"``, ``"rad"``, or ``""`` for a generic task's error norm.
        tolerance: The tolerance it must meet (same unit).
        level: Priority level (1-based); 0 for a hard constraint.
    """

    task: str
    quantity: str
    value: float
    unit: str
    tolerance: float
    level: int

    @property
    def within(self) -> bool:
        """True when ``value <= tolerance``."""
        return self.value <= self.tolerance

    def __str__(self) -> str:
        unit = f" {self.unit}" if self.unit else ""
        mark = "<=" if self.within else ">"
        value, tol = f"{self.value:.3g}{unit}", f"{self.tolerance:.3g}{unit}"
        return f"{self.task} {self.quantity} {value} {mark} {tol}"


@dataclass
class IKResult:
    """The outcome of :func:`taskqp.ik.solve`; a failure is a result, never an exception.

    Attributes:
        q: The configuration reached (nq): the converged one, else the best one seen
            (smallest error at the highest level, over every restart).
        success: True when every goal task is within its tolerance at ``q``.
        errors: Per-task errors at ``q``, with units and tolerances.
        iterations: Velocity solves spent, over every restart.
        restarts: Random restarts used.
        reason: Why it stopped.
        message: One line for people: the reason and the worst error.
        loop: Which loop iterated: ``"compiled"`` (the one-call step's, see
            :mod:`taskqp.ik.kernel_loop`) or ``"python"``.
    """

    q: np.ndarray
    success: bool
    errors: tuple[TaskError, ...]
    iterations: int
    restarts: int
    reason: StopReason
    message: str = ""
    loop: str = "python"

    @classmethod
    def stopped(
        cls,
        q: np.ndarray,
        success: bool,
        errors: tuple[TaskError, ...],
        iterations: int,
        restarts: int,
        reason: StopReason,
        loop: str = "python",
    ) -> IKResult:
        """The result of a loop that stopped for ``reason``, with its one-line message."""
        message = _message(success, reason, errors, iterations, restarts)
        return cls(q, success, errors, iterations, restarts, reason, message, loop)

    def error(self, task: str, quantity: str | None = None) -> float:
        """The error of ``task`` (its name); ``quantity`` picks among several (a frame's two).

        Raises:
            KeyError: no such task (or quantity) among the goals.
        """
        found = [e for e in self.errors if e.task == task and quantity in (None, e.quantity)]
        if not found:
            names = sorted({f"{e.task}/{e.quantity}" for e in self.errors})
            raise KeyError(f"no goal error {task!r}/{quantity!r}; goals: {', '.join(names)}")
        if len(found) > 1:
            kinds = ", ".join(e.quantity for e in found)
            raise KeyError(f"task {task!r} has several errors ({kinds}); pass quantity=")
        return found[0].value

    @property
    def worst(self) -> TaskError | None:
        """The error furthest above (or closest to) its tolerance, relative to it."""
        if not self.errors:
            return None
        return max(self.errors, key=lambda e: e.value / e.tolerance)

    def __str__(self) -> str:
        return self.message or f"IKResult(success={self.success}, reason={self.reason})"


@dataclass
class BatchResult(Sequence):
    """Results of :func:`taskqp.ik.solve_batch`, in the order of the input.

    For targets, item ``i`` is the :class:`IKResult` of target ``i``. For clips, item
    ``i`` is the list of results of clip ``i``, frame by frame.
    """

    results: list = field(default_factory=list)
    #: Engine and worker count used (for reports; the results do not depend on them).
    engine: str = "serial"
    workers: int = 1

    def __len__(self) -> int:
        return len(self.results)

    def __getitem__(self, i):  # type: ignore[override]
        return self.results[i]

    def __iter__(self) -> Iterator:
        return iter(self.results)

    def flat(self) -> list[IKResult]:
        """Every :class:`IKResult`, clips unrolled frame by frame."""
        out: list[IKResult] = []
        for r in self.results:
            out.extend(r if isinstance(r, list) else [r])
        return out

    @property
    def success(self) -> np.ndarray:
        """One bool per solve (clips unrolled)."""
        return np.array([r.success for r in self.flat()], dtype=bool)

    @property
    def success_rate(self) -> float:
        """Fraction of solves that converged."""
        s = self.success
        return float(s.mean()) if s.size else 0.0

    @property
    def q(self) -> np.ndarray:
        """The configurations reached, one row per solve (clips unrolled)."""
        return np.array([r.q for r in self.flat()])

    @property
    def iterations(self) -> np.ndarray:
        """Iterations per solve (clips unrolled)."""
        return np.array([r.iterations for r in self.flat()], dtype=int)


def _message(
    success: bool, reason: StopReason, errors: Sequence[TaskError], iterations: int, restarts: int
) -> str:
    spent = f"{iterations} iteration(s), {restarts} restart(s)"
    if success:
        return f"converged after {spent}"
    worst = max(errors, key=lambda e: e.value / e.tolerance)
    why = {
        StopReason.MAX_ITERATIONS: "iteration budget spent",
        StopReason.STALLED: "progress stalled with no restart left",
        StopReason.SOLVER_FAILED: "the velocity solver failed with no restart left",
    }.get(reason, str(reason))
    return f"not converged ({why}) after {spent}; worst: {worst}"
