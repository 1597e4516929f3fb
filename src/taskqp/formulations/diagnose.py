"""Which hard constraints conflict: relax them one at a time, then in pairs."""

from __future__ import annotations

from itertools import combinations
from typing import Any

from ..configuration import AnyConfiguration


def conflicting_constraints(
    formulation: Any, configuration: AnyConfiguration, dt: float
) -> list[str]:
    """Names of constraints that fail alone against the limits, else of conflicting pairs.

    ``formulation`` is a :class:`~taskqp.formulations.lexicographic.LexicographicQP`;
    each subset is tried with its public ``constraints_hold``.
    """

    def holds(subset: list) -> bool:
        return bool(formulation.constraints_hold(configuration, dt, subset))

    constraints = list(formulation.owner.constraints)
    alone = [c.name for c in constraints if not holds([c])]
    if alone:
        return [f"{n} (cannot hold within the limits)" for n in alone]
    pairs = []
    if len(constraints) <= 8:
        for a, b in combinations(constraints, 2):
            if not holds([a, b]):
                pairs.append(f"{a.name} vs {b.name}")
    return pairs
