"""Which hard constraints conflict: relax them one at a time, then in pairs."""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from itertools import combinations
from typing import Any

from ..configuration import AnyConfiguration


def constraint_labels(constraints: Sequence[Any]) -> list[str]:
    """Each constraint's name, with its place ``(constraints[i])`` when another shares it.

    Two tasks built alike share their default name (``frame:panda_hand``); a message
    saying "frame:panda_hand vs frame:panda_hand" would not tell them apart.
    """
    names = [getattr(c, "name", type(c).__name__) for c in constraints]
    counts = Counter(names)
    return [n if counts[n] == 1 else f"{n} (constraints[{i}])" for i, n in enumerate(names)]


def conflicting_constraints(
    formulation: Any, configuration: AnyConfiguration, dt: float
) -> list[str]:
    """Names of constraints that fail alone against the limits, else of conflicting pairs.

    ``formulation`` is a :class:`~taskqp.formulations.lexicographic.LexicographicQP`;
    each subset is tried with its public ``constraints_hold``.
    """

    def holds(subset: list) -> bool:
        return bool(formulation.constraints_hold(configuration, dt, subset))

    constraints = list(formulation.spec.constraints)
    labels = constraint_labels(constraints)
    alone = [label for c, label in zip(constraints, labels, strict=True) if not holds([c])]
    if alone:
        return [f"{n} (cannot hold within the limits)" for n in alone]
    pairs = []
    if len(constraints) <= 8:
        for (a, la), (b, lb) in combinations(zip(constraints, labels, strict=True), 2):
            if not holds([a, b]):
                pairs.append(f"{la} vs {lb}")
    return pairs
