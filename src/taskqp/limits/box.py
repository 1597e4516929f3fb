"""Combining limits into one velocity box that never makes the QP infeasible.

Rule (precedence, highest first):

1. :class:`~taskqp.limits.VelocityLimit` (``precedence = 0``): physical, always wins.
2. :class:`~taskqp.limits.AccelerationLimit` (``precedence = 1``): physical too,
   but it yields to velocity limits (when the previous velocity is further than
   one step's acceleration from the velocity box, the best one can do is the
   nearest velocity of that box).
3. :class:`~taskqp.limits.ConfigurationLimit` and any other limit
   (``precedence = 2`` unless the class says otherwise).

Limits are applied in that order (ties in list order). Each one's box is
intersected with the box built so far; where the intersection would be empty,
its bound is **clipped into** the box built so far instead, i.e.
``lower_new = clip(lower, L, U)``, ``upper_new = clip(upper, L, U)``. For a joint
past its upper position limit by more than the velocity limit allows to undo
in one step, ``upper_cfg < L`` and the box becomes ``[L, L]``: move back at the
largest speed the physical limits allow. A joint exactly on, or slightly past,
a limit gets ``upper_cfg ≤ 0``, which still admits velocities back inside. So
the robot's own limits alone never make the QP infeasible, and no bound is
ever relaxed beyond what a higher-precedence limit imposes.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

from ..configuration import AnyConfiguration
from ..exceptions import LimitError
from .limit import Limit

_DEFAULT_PRECEDENCE = 2


@dataclass
class Box:
    """``lower ≤ v ≤ upper`` (size nv, ±inf where free) and which limit set each side.

    Attributes:
        lower, upper: Bounds on v (rad/s or m/s).
        lower_source, upper_source: Name of the limit that set each side (None where free).
        clipped: Indices where a lower-precedence bound had to be clipped into
            a higher-precedence one (e.g. a joint outside its position limits).
    """

    lower: np.ndarray
    upper: np.ndarray
    lower_source: list[str | None]
    upper_source: list[str | None]
    clipped: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))

    @property
    def nv(self) -> int:
        return int(self.lower.size)

    def active(self, v: np.ndarray, tol: float = 1e-9) -> list[tuple[int, str, str | None]]:
        """``(index, "lower" | "upper", source)`` for every bound ``v`` touches (within tol)."""
        v = np.asarray(v, dtype=float).reshape(-1)
        out: list[tuple[int, str, str | None]] = []
        scale_lo = tol * (1.0 + np.abs(np.where(np.isfinite(self.lower), self.lower, 0.0)))
        scale_hi = tol * (1.0 + np.abs(np.where(np.isfinite(self.upper), self.upper, 0.0)))
        for i in np.flatnonzero(v <= self.lower + scale_lo):
            out.append((int(i), "lower", self.lower_source[i]))
        for i in np.flatnonzero(v >= self.upper - scale_hi):
            out.append((int(i), "upper", self.upper_source[i]))
        return sorted(out)


def _name(limit: Limit, index: int) -> str:
    return getattr(limit, "name", "") or f"{type(limit).__name__}#{index}"


def velocity_box(limits: Iterable[Limit], configuration: AnyConfiguration, dt: float) -> Box:
    """Combine ``limits`` at ``configuration`` into one :class:`Box` (see the module rule).

    Raises:
        LimitError: a limit returned bounds of the wrong size, NaN, or lower > upper.
    """
    nv = configuration.nv
    lower = np.full(nv, -np.inf)
    upper = np.full(nv, np.inf)
    lower_source: list[str | None] = [None] * nv
    upper_source: list[str | None] = [None] * nv
    clipped = np.zeros(nv, dtype=bool)
    ordered = sorted(
        enumerate(limits),
        key=lambda item: (getattr(item[1], "precedence", _DEFAULT_PRECEDENCE), item[0]),
    )
    for index, limit in ordered:
        if not callable(getattr(limit, "compute_bounds", None)):
            raise LimitError(
                f"limits[{index}] is {limit!r}, not a limit; pass objects such as "
                "ConfigurationLimit(), VelocityLimit(), AccelerationLimit(a_max)"
            )
        name = _name(limit, index)
        lo, hi = limit.compute_bounds(configuration, dt)
        lo = np.asarray(lo, dtype=float).reshape(-1)
        hi = np.asarray(hi, dtype=float).reshape(-1)
        if lo.size != nv or hi.size != nv:
            raise LimitError(
                f"limit {name!r} returned bounds of size {lo.size}/{hi.size}, not nv={nv}"
            )
        if np.any(np.isnan(lo)) or np.any(np.isnan(hi)):
            raise LimitError(f"limit {name!r} returned NaN bounds")
        crossed = np.flatnonzero(lo > hi)
        if crossed.size:
            i = int(crossed[0])
            raise LimitError(
                f"limit {name!r} returned lower {lo[i]:.6g} > upper {hi[i]:.6g} at v[{i}]"
            )
        # Outside the current box on the far side: clipping turns an empty
        # intersection into the nearest admissible velocity.
        outside = (hi < lower) | (lo > upper)
        clipped |= outside
        new_lo = np.clip(lo, lower, upper)
        new_hi = np.clip(hi, lower, upper)
        for i in np.flatnonzero(new_lo > lower):
            lower_source[i] = name
        for i in np.flatnonzero(new_hi < upper):
            upper_source[i] = name
        lower, upper = new_lo, new_hi
    return Box(lower, upper, lower_source, upper_source, np.flatnonzero(clipped))
