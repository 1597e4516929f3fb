"""What a QP formulation reports besides the velocity."""

from __future__ import annotations

from dataclasses import dataclass, field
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


@dataclass
class SolveResult:
    """Velocity and diagnostics of one solve.

    ``active`` (the limits and hard inequality rows that hold with equality at
    ``v``) is worked out on first access, so a control loop that never reads it
    does not pay for the names.
    """

    v: np.ndarray
    method: str
    backend: str
    levels: list[LevelReport] = field(default_factory=list)
    qp_calls: int = 0
    hard: Any = None
    active_tolerance: float = 1e-9
    #: Set when the compiled kernel could not finish the step and an exact Python
    #: backend solved it instead: ``"daqp (why)"``.
    fallback: str | None = None
    _active: list[str] | None = None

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
