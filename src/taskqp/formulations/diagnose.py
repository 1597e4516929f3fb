"""Which hard constraints conflict: relax them one at a time, then in pairs."""

from __future__ import annotations

from itertools import combinations
from typing import Any

from ..configuration import AnyConfiguration
from ..exceptions import InfeasibleError, SolverError
from .hard import gather_hard


def _holds(formulation: Any, configuration: AnyConfiguration, dt: float, subset: list) -> bool:
    """Whether ``subset`` of the constraints can hold within the limits on its own."""
    from .result import SolveResult

    hard = gather_hard(configuration, dt, formulation.owner.limits, subset)
    try:
        _, report = formulation._hard_level(hard, "diagnose", SolveResult(hard.lb, "", ""))
    except (InfeasibleError, SolverError):
        return False
    return report is None or formulation._held(report)


def conflicting_constraints(
    formulation: Any, configuration: AnyConfiguration, dt: float
) -> list[str]:
    """Names of constraints that fail alone against the limits, else of conflicting pairs."""
    constraints = list(formulation.owner.constraints)
    alone = [c.name for c in constraints if not _holds(formulation, configuration, dt, [c])]
    if alone:
        return [f"{n} (cannot hold within the limits)" for n in alone]
    pairs = []
    if len(constraints) <= 8:
        for a, b in combinations(constraints, 2):
            if not _holds(formulation, configuration, dt, [a, b]):
                pairs.append(f"{a.name} vs {b.name}")
    return pairs
