"""What Saturation in the Null Space reports for one priority level."""

from __future__ import annotations

from .result import LevelReport


class SnsLevelReport(LevelReport):
    """A :class:`~taskqp.formulations.result.LevelReport` with the level's saturation.

    Attributes:
        scale: The task scale ``s`` in [0, 1] the level was realised at: 1 when the
            box let it through whole, less when no set of saturated joints could
            (the level then asks ``s`` times its own change of the task).
        saturated: Names of the joints this level held at a bound
            (``"joint3 (v[2])"``, or ``"v[2]"`` without a model), in the order saturated.
        saturated_indices: Their tangent indices.
        sides: ``"upper"`` or ``"lower"``, the bound each was held at.
        events: Saturations and releases the level's search went through.
    """

    def __init__(self, label: str) -> None:
        super().__init__(label)
        self.scale = 1.0
        self.saturated: list[str] = []
        self.saturated_indices: list[int] = []
        self.sides: list[str] = []
        self.events = 0

    def __repr__(self) -> str:
        return (
            f"SnsLevelReport(label={self.label!r}, scale={self.scale!r}, "
            f"saturated={self.saturated!r}, residual={self.residual!r}, rank={self.rank!r}, "
            f"freedom={self.freedom!r})"
        )
