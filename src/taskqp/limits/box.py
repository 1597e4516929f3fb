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

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from .._validation import first_crossed
from ..configuration import AnyConfiguration
from ..exceptions import LimitError
from ..tasks.task import BaseTask
from .limit import Limit


class _Sources(Sequence):
    """Read-only sequence: the name of the limit that set each side of the box (None if free).

    Stores the winning limit's position per index; names are only made when
    someone reads them (messages, :meth:`VelocityBox.active`), not on every step.
    """

    def __init__(self, winner: np.ndarray, limits: Sequence[Limit]) -> None:
        self._winner = winner
        self._limits = limits

    def __getitem__(self, i):  # type: ignore[override]
        if isinstance(i, slice):
            return [self[k] for k in range(*i.indices(len(self)))]
        j = int(self._winner[i])
        return None if j < 0 else _name(self._limits[j], j)

    def __len__(self) -> int:
        return int(self._winner.size)

    def __eq__(self, other: object) -> bool:
        if isinstance(other, Sequence):
            return list(self) == list(other)
        return NotImplemented

    def __repr__(self) -> str:
        return repr(list(self))


@dataclass
class VelocityBox:
    """``lower ≤ v ≤ upper`` (size nv, ±inf where free) and which limit set each side.

    Attributes:
        lower, upper: Bounds on v (rad/s or m/s).
        lower_source, upper_source: Name of the limit that set each side (None where free).
        clipped: Indices where a lower-precedence bound had to be clipped into
            a higher-precedence one (e.g. a joint outside its position limits).

    Which limit set which side is worked out when first asked for (reports,
    messages), from the limits' own bounds kept as they were applied, so a
    control step that never asks does not pay for it.
    """

    lower: np.ndarray
    upper: np.ndarray
    #: ``(position in limits, lower, upper)`` of each limit, in the order applied.
    parts: list[tuple[int, np.ndarray, np.ndarray]] = field(default_factory=list, repr=False)
    limits: Sequence[Limit] = field(default_factory=list, repr=False)
    _provenance: tuple | None = field(default=None, repr=False, compare=False)

    def _who(self) -> tuple[_Sources, _Sources, np.ndarray]:
        if self._provenance is None:
            self._provenance = _replay(self.parts, self.limits, self.nv)
        return self._provenance

    @property
    def lower_source(self) -> Sequence[str | None]:
        return self._who()[0]

    @property
    def upper_source(self) -> Sequence[str | None]:
        return self._who()[1]

    @property
    def clipped(self) -> np.ndarray:
        return self._who()[2]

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
            out.append((int(i), "lower", self.lower_source[int(i)]))
        for i in np.flatnonzero(v >= self.upper - scale_hi):
            out.append((int(i), "upper", self.upper_source[int(i)]))
        return sorted(out)


def _name(limit: Limit, index: int) -> str:
    return limit.name or f"{type(limit).__name__}#{index}"


def velocity_box(
    limits: Iterable[Limit], configuration: AnyConfiguration, dt: float
) -> VelocityBox:
    """Combine ``limits`` at ``configuration`` into one :class:`VelocityBox` (see the module rule).

    Raises:
        LimitError: a limit returned bounds of the wrong size, NaN, or lower > upper.
    """
    limits = list(limits)
    return combine_limits(precedence_order(limits), limits, configuration, dt)


def check_limits(limits: Sequence[Limit]) -> None:
    """Raise :class:`LimitError` for an entry of ``limits=`` that is not a limit.

    A task there (mink passes its collision avoidance as a limit) gets its own
    message: tasks are constraints or levels, and their ``compute_bounds`` is
    not a velocity box.
    """
    for index, limit in enumerate(limits):
        if isinstance(limit, BaseTask):
            kind = "an inequality task" if limit.is_inequality else "a task"
            raise LimitError(
                f"limits[{index}] is {kind} ({limit.name!r}); limits= takes velocity limits "
                "(ConfigurationLimit, VelocityLimit, AccelerationLimit). Hold a task as a hard "
                f"constraint with constraints=[{limit.name}] or put it in a level of the stack"
            )
        if isinstance(limit, type) and issubclass(limit, Limit):
            raise LimitError(
                f"limits[{index}] is the class {limit.__name__}, not a limit; pass an "
                f"instance: {limit.__name__}(...)"
            )
        if not isinstance(limit, Limit):
            raise LimitError(
                f"limits[{index}] is {limit!r}, not a limit; pass objects such as "
                "ConfigurationLimit(), VelocityLimit(), AccelerationLimit(a_max), or an "
                "instance of a subclass of taskqp.limits.Limit (it defines compute_bounds)"
            )


def precedence_order(limits: Sequence[Limit]) -> list[tuple[int, Limit]]:
    """``(position, limit)`` in the order the module rule applies them (checked to be limits).

    A control loop with a fixed list of limits works this out once
    (:class:`~taskqp.problem.ProblemLayout` does) and calls :func:`combine_limits`.
    """
    check_limits(limits)
    return sorted(
        enumerate(limits),
        key=lambda item: (item[1].precedence, item[0]),
    )


def combine_limits(
    ordered: Sequence[tuple[int, Limit]],
    limits: Sequence[Limit],
    configuration: AnyConfiguration,
    dt: float,
) -> VelocityBox:
    """:func:`velocity_box` for limits already put in order by :func:`precedence_order`."""
    nv = configuration.nv
    lower: np.ndarray | None = None
    upper: np.ndarray | None = None
    parts: list[tuple[int, np.ndarray, np.ndarray]] = []
    for index, limit in ordered:
        lo, hi = limit.compute_bounds(configuration, dt)
        if not (limit.fresh_bounds and type(lo) is np.ndarray):
            # Copies: the sources are worked out later, from bounds a limit may reuse as
            # buffers (the built-in limits return new float arrays: fresh_bounds).
            lo = np.array(lo, dtype=float).reshape(-1)
            hi = np.array(hi, dtype=float).reshape(-1)
        if lo.size != nv or hi.size != nv:
            raise LimitError(
                f"limit {_name(limit, index)!r} returned bounds of size {lo.size}/{hi.size}, "
                f"not nv={nv}"
            )
        if not (lo <= hi).all():  # false for NaN as well as for crossed sides
            if np.isnan(lo).any() or np.isnan(hi).any():
                raise LimitError(f"limit {_name(limit, index)!r} returned NaN bounds")
            i = first_crossed(lo, hi) or 0  # some side crossed, and none is NaN
            raise LimitError(
                f"limit {_name(limit, index)!r} returned lower {lo[i]:.6g} > upper {hi[i]:.6g} "
                f"at v[{i}]"
            )
        parts.append((index, lo, hi))
        if lower is None or upper is None:  # the first box: nothing to intersect with yet
            lower, upper = lo, hi
            continue
        lower, upper = _clip_into(lo, hi, lower, upper)
    if lower is None or upper is None:
        lower, upper = np.full(nv, -np.inf), np.full(nv, np.inf)
    elif len(parts) == 1:
        lower, upper = lower.copy(), upper.copy()  # the limit's own arrays stay in `parts`
    return VelocityBox(lower, upper, parts, limits)


def _clip_into(
    lo: np.ndarray, hi: np.ndarray, lower: np.ndarray, upper: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """A limit's box ``[lo, hi]`` intersected with the box built so far, ``[lower, upper]``.

    Where they do not overlap (the limit lies outside on the far side), its bounds
    are clipped into the box instead: the nearest admissible velocity. This is
    ``np.clip(x, lower, upper)`` without its Python-level overhead (lower <= upper).
    """
    return np.minimum(np.maximum(lo, lower), upper), np.minimum(np.maximum(hi, lower), upper)


def _replay(
    parts: list[tuple[int, np.ndarray, np.ndarray]], limits: Sequence[Limit], nv: int
) -> tuple[_Sources, _Sources, np.ndarray]:
    """Which limit set each side and where a bound was clipped, as :func:`velocity_box` built it."""
    lower_winner, upper_winner = np.full(nv, -1), np.full(nv, -1)
    clipped = np.zeros(nv, dtype=bool)
    lower: np.ndarray | None = None
    upper: np.ndarray | None = None
    for index, lo, hi in parts:
        if lower is None or upper is None:
            np.copyto(lower_winner, index, where=lo > -np.inf)
            np.copyto(upper_winner, index, where=hi < np.inf)
            lower, upper = lo, hi
            continue
        clipped |= (hi < lower) | (lo > upper)
        new_lo, new_hi = _clip_into(lo, hi, lower, upper)
        np.copyto(lower_winner, index, where=new_lo > lower)
        np.copyto(upper_winner, index, where=new_hi < upper)
        lower, upper = new_lo, new_hi
    return _Sources(lower_winner, limits), _Sources(upper_winner, limits), np.flatnonzero(clipped)
