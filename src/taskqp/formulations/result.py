"""What a QP formulation reports besides the velocity."""

from __future__ import annotations

from dataclasses import dataclass, field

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
    """Velocity and diagnostics of one solve."""

    v: np.ndarray
    method: str
    backend: str
    levels: list[LevelReport] = field(default_factory=list)
    active: list[str] = field(default_factory=list)
    qp_calls: int = 0

    @property
    def anything_active(self) -> bool:
        """True if a limit or hard inequality held with equality at ``v``."""
        return bool(self.active)
