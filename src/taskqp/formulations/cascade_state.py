"""What a lexicographic solve carries from level to level: v*, the freedom Z, the hard set."""

from __future__ import annotations

import numpy as np

from ..problem.hard import HardSet

_largest = np.maximum.reduce  # np.max's Python wrapper costs more than the reduction here


class CascadeState:
    """``v*`` realising the levels so far, the basis ``Z`` of what they leave, the growing hard set.

    Attributes:
        v: The velocity so far (nv).
        Z: Orthonormal basis (nv x r) of the freedom left, or None for all of R^nv.
        hard: The box, the hard rows and the inequality rows of the levels above
            (held at the slack they reached).
        rounding: Largest overshoot of a hard row or bound that an accepted level
            QP left in ``v`` (rows' units): within the backend's tolerance, so the
            levels below forgive it (:func:`~taskqp.formulations.level_constraints.row_slop`).
    """

    def __init__(self, nv: int, hard: HardSet) -> None:
        self.v = np.zeros(nv)
        self.Z: np.ndarray | None = None  # None: identity (all of R^nv is free)
        self.hard = hard
        self.rounding = 0.0

    @property
    def scale(self) -> float:
        """``1 + max |v*|``: the size rounding of the levels above is measured against."""
        return 1.0 + (float(_largest(np.abs(self.v))) if self.v.size else 0.0)

    @property
    def freedom(self) -> int:
        return self.v.size if self.Z is None else self.Z.shape[1]

    def basis(self) -> np.ndarray:
        return np.eye(self.v.size) if self.Z is None else self.Z
