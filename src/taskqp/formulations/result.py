"""What a QP formulation reports besides the velocity."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass
class LevelReport:
    """One priority level after the solve.

    Attributes:
        label: ``level k (tasks)``.
        residual: ``‖diag(c)(A v − b)‖`` of the equality rows (units of the rows).
        slack: ``‖diag(c) s‖`` of the inequality rows' violation.
        rank: Directions this level fixed (equality rows, after truncation).
        freedom: Dimension of the freedom left below this level.
        used_qp: Whether a QP was needed (something active), or the closed form sufficed.
    """

    label: str
    residual: float = 0.0
    slack: float = 0.0
    rank: int = 0
    freedom: int = 0
    used_qp: bool = False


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
