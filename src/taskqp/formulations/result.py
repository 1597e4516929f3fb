"""What a QP formulation reports besides the velocity."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np


class LevelReport:
    """One priority level after the solve.

    Attributes:
        label: ``level k (tasks)``.
        residual: ``‖diag(c)(A v − b)‖`` of the equality rows (units of the rows),
            worked out on first read when the formulation deferred it.
        slack: ``‖diag(c) s‖`` of the inequality rows' violation.
        rank: Directions this level fixed (equality rows, after truncation).
        freedom: Dimension of the freedom left below this level.
        used_qp: Whether a QP was needed (something active), or the closed form sufficed.
        unsolved: The level's QP could not be solved (by any backend) although the
            velocity of the levels above keeps every limit and hard row: the level
            kept that velocity, its own rows not improved. ``last_result.fallback``
            says so too; a control loop may carry on, a test should look.
    """

    def __init__(
        self,
        label: str,
        residual: float = 0.0,
        slack: float = 0.0,
        rank: int = 0,
        freedom: int = 0,
        used_qp: bool = False,
    ) -> None:
        self.label = label
        self._residual = float(residual)
        self._rows: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self.slack = slack
        self.rank = rank
        self.freedom = freedom
        self.used_qp = used_qp
        self.unsolved = False

    def defer_residual(self, A: np.ndarray, b: np.ndarray, v: np.ndarray) -> None:
        """Keep ``‖A v − b‖`` to be computed when read (``v`` must not change afterwards)."""
        self._rows = (A, b, v)

    def evaluate_at(self, v: np.ndarray) -> None:
        """Make a deferred residual use ``v`` (e.g. the result's own copy of the velocity)."""
        if self._rows is not None:
            self._rows = (self._rows[0], self._rows[1], v)

    @property
    def residual(self) -> float:
        if self._rows is not None:
            A, b, v = self._rows
            r = A @ v - b
            self._residual, self._rows = float(np.sqrt(r @ r)), None
        return self._residual

    @residual.setter
    def residual(self, value: float) -> None:
        self._residual, self._rows = float(value), None

    def __repr__(self) -> str:
        return (
            f"LevelReport(label={self.label!r}, residual={self.residual!r}, slack={self.slack!r}, "
            f"rank={self.rank!r}, freedom={self.freedom!r}, used_qp={self.used_qp!r})"
        )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, LevelReport):
            return NotImplemented
        fields = ("label", "residual", "slack", "rank", "freedom", "used_qp")
        return all(getattr(self, f) == getattr(other, f) for f in fields)


class SolveResult:
    """Velocity and diagnostics of one solve.

    ``active`` (the limits and hard inequality rows that hold with equality at
    ``v``) is worked out on first access, so a control loop that never reads it
    does not pay for the names. So are ``levels`` when a formulation hands over a
    function that makes them (the compiled kernel's per-level figures).

    Attributes:
        v: The velocity (nv).
        method: ``"lexicographic"``, ``"weighted"``...
        backend: Name of what solved the QPs (``"kernel"``, ``"daqp"``...).
        levels: One :class:`LevelReport` per priority level (the hard level first
            when constraints gave rows, in the lexicographic formulation).
        qp_calls: QPs solved (0: every level took its closed-form step).
        hard: The hard limits and rows (for ``active``).
        active_tolerance: Distance to a side under which it counts as active.
        fallback: None when the chosen backend solved every QP of the step. Else
            what took over: for the compiled kernel ``"daqp (why)"`` (the Python
            reference on DAQP solved the step); for a cascade on a named backend
            the levels an exact backend re-solved after it failed, e.g.
            ``"level 3: kernel (no solution found)"``.
        outside_limits: Joints that were outside their position range at the
            configuration solved (``"joint: q = 3.2 outside [-2.9, 2.9]"``), as a
            :class:`~taskqp.Solver` with a ``ConfigurationLimit`` finds them at
            its first solve (or the first after ``reset()``) and at every step
            until they are back inside; empty otherwise.
        projection: What the position-level projection onto the hard frame and
            CoM constraints did at this step (a
            :class:`~taskqp.ProjectionReport`: iterations, residuals in m and
            rad, joints that bounded it, the velocity it added to ``v``), or None
            when the solver projects nothing. ``v`` is the solve's own answer;
            the solver returned ``v + projection.correction``.
    """

    def __init__(
        self,
        v: np.ndarray,
        method: str,
        backend: str,
        levels: list[LevelReport] | None = None,
        qp_calls: int = 0,
        hard: Any = None,
        active_tolerance: float = 1e-9,
        fallback: str | None = None,
    ) -> None:
        self.v = v
        self.method = method
        self.backend = backend
        self._levels = [] if levels is None else levels
        self._make_levels: Callable[[], list[LevelReport]] | None = None
        self.qp_calls = qp_calls
        self._hard = hard
        self._make_hard: Callable[[], Any] | None = None
        self.active_tolerance = active_tolerance
        self.fallback = fallback
        self.outside_limits: list[str] = []
        self.projection: Any = None
        self._active: list[str] | None = None

    @property
    def levels(self) -> list[LevelReport]:
        if self._make_levels is not None:
            self._levels, self._make_levels = self._make_levels(), None
        return self._levels

    @levels.setter
    def levels(self, reports: list[LevelReport]) -> None:
        self._levels, self._make_levels = list(reports), None

    def defer_levels(self, make: Callable[[], list[LevelReport]]) -> None:
        """Make the level reports with ``make()`` when first read."""
        self._make_levels = make

    @property
    def hard(self) -> Any:
        # Documented with the class's attributes (a docstring here would say it twice).
        if self._make_hard is not None:
            self._hard, self._make_hard = self._make_hard(), None
        return self._hard

    @hard.setter
    def hard(self, value: Any) -> None:
        self._hard, self._make_hard = value, None

    def defer_hard(self, make: Callable[[], Any]) -> None:
        """Make :attr:`hard` with ``make()`` when first read (from copies taken now)."""
        self._make_hard = make

    @property
    def active(self) -> list[str]:
        """Names of the bounds and hard rows active at ``v``."""
        if self._active is None:
            self._active = (
                [] if self.hard is None else self.hard.active(self.v, tol=self.active_tolerance)
            )
        return self._active

    @active.setter
    def active(self, names: list[str]) -> None:
        self._active = list(names)

    @property
    def anything_active(self) -> bool:
        """True if a limit or hard inequality held with equality at ``v``."""
        return bool(self.active)

    def _headline(self) -> str:
        speed = float(np.sqrt(self.v @ self.v)) if self.v.size else 0.0
        text = (
            f"{self.method} on {self.backend}: {len(self.levels)} level(s), "
            f"{self.qp_calls} QP(s), |v| = {speed:.4g}"
        )
        if self.fallback:
            text += f", fallback {self.fallback}"
        if self.outside_limits:
            text += f", {len(self.outside_limits)} joint(s) outside their limits"
        return text

    def __repr__(self) -> str:
        """One line: method, backend, level and QP counts, ‖v‖ (no arrays, no model)."""
        return f"SolveResult({self._headline()})"

    def summary(self) -> str:
        """A small text table: one row per level, then the active bounds and any warnings.

        Residual and slack are in the units of the level's rows (m/s, rad/s...),
        ``rank`` the directions the level fixed and ``free`` those left below it.
        """
        lines = [self._headline()]
        reports = self.levels
        if reports:
            width = max(len("level"), *(len(r.label) for r in reports))
            lines.append(
                f"  {'level':<{width}}  {'residual':>10}  {'slack':>10}  {'rank':>4}  "
                f"{'free':>4}  qp"
            )
            for r in reports:
                lines.append(
                    f"  {r.label:<{width}}  {r.residual:>10.3g}  {r.slack:>10.3g}  "
                    f"{r.rank:>4}  {r.freedom:>4}  "
                    f"{'unsolved' if r.unsolved else 'yes' if r.used_qp else 'no'}"
                )
        active = self.active
        lines.append(f"  active: {', '.join(active) if active else 'none'}")
        for entry in self.outside_limits:
            lines.append(f"  outside its limits: {entry}")
        return "\n".join(lines)
