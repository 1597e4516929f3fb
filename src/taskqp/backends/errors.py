"""The errors a backend raises for a failed solve, worded the same way for every backend."""

from __future__ import annotations

from ..exceptions import InfeasibleError, SolverError


def where(level: int | None) -> str:
    """``" at priority level 3"`` for messages, or ``""`` when the QP has no level."""
    return "" if level is None else f" at priority level {level}"


def failure(
    backend: str, status: str, level: int | None, infeasible: bool = False, hint: str = ""
) -> SolverError:
    """The error a backend raises for a bad status (InfeasibleError if ``infeasible``)."""
    if infeasible:
        return InfeasibleError(
            f"{backend}: the hard constraints and limits cannot all hold{where(level)} "
            f"(status {status}){'; ' + hint if hint else ''}",
            backend=backend,
            status=status,
            level=level,
        )
    return SolverError(
        f"{backend} did not solve the QP{where(level)}: status {status}"
        f"{'; ' + hint if hint else ''}",
        backend=backend,
        status=status,
        level=level,
    )
