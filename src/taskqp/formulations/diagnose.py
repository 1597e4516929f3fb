"""Which hard constraints conflict: relax them one at a time, then in pairs."""

from __future__ import annotations

from itertools import combinations
from typing import Any

from ..configuration import AnyConfiguration
from ..exceptions import InfeasibleError, SolverError
from ..tasks.task import InequalityRows
from .hard import gather_hard


def _holds(formulation: Any, configuration: AnyConfiguration, dt: float, subset: list) -> bool:
    from .lexicographic import HARD_TOLERANCE, _Cascade
    from .result import SolveResult

    owner = formulation.owner
    hard = gather_hard(configuration, dt, owner.limits, subset)
    state = _Cascade(configuration.nv, hard.copy())
    state.hard.C = hard.C[:0]
    state.hard.l = hard.l[:0]
    state.hard.u = hard.u[:0]
    state.hard.ineq_names = []
    ineq = (
        [InequalityRows(hard.C, hard.l, hard.u, hard.l * 0 + 1, "constraints")]
        if hard.C.shape[0]
        else []
    )
    try:
        report = formulation._step(
            state,
            hard.E,
            hard.d,
            ineq,
            owner.eps,
            "diagnose",
            "diagnose",
            SolveResult(hard.lb, "diagnose", ""),
        )
    except (InfeasibleError, SolverError):
        return False
    held = max(HARD_TOLERANCE, formulation._hard_tolerance())
    return report.residual <= held and report.slack <= held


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
