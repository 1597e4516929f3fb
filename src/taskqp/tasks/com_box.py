"""Keep the centre of mass inside an axis-aligned box of the world frame."""

from __future__ import annotations

import numpy as np

from .._validation import check_gain, first_crossed
from ..configuration import AnyConfiguration
from ..exceptions import NonFiniteError, ShapeError, TaskDefinitionError
from .task import InequalityRows, InequalityTask


class ComBoxTask(InequalityTask):
    """``lower ≤ c(q) ≤ upper`` (world frame, m) as velocity rows.

    With ``c`` the CoM and ``J_c`` its Jacobian, the rows are

        gain (lower − c) / dt ≤ J_c v ≤ gain (upper − c) / dt

    so one step of ``v`` covers at most the fraction ``gain`` of the distance to
    each face. If the CoM is outside the box the bounds push it back in.

    Args:
        lower: Lower corner (3, m; -inf for an open side, e.g. the z axis).
        upper: Upper corner (3, m; +inf for an open side).
        gain: Fraction of the distance to a face allowed per step, in [0, 1].
        cost: Slack cost per axis when used as a soft priority level.
    """

    def __init__(
        self,
        lower: np.ndarray,
        upper: np.ndarray,
        gain: float = 0.5,
        cost: float | np.ndarray = 1.0,
        name: str | None = None,
    ) -> None:
        super().__init__(cost, name or "com_box")
        self.gain = check_gain(gain, self.name, "of the distance to a face allowed per step")
        self.set_box(lower, upper)

    def set_box(self, lower: np.ndarray, upper: np.ndarray) -> None:
        """Change the box (3 + 3, m, world frame)."""
        lo = np.asarray(lower, dtype=float).reshape(-1)
        hi = np.asarray(upper, dtype=float).reshape(-1)
        if lo.size != 3 or hi.size != 3:
            raise ShapeError(f"{self.name!r}: lower and upper must have 3 entries (x, y, z)")
        if np.any(np.isnan(lo)) or np.any(np.isnan(hi)):
            raise NonFiniteError(f"{self.name!r}: the box holds NaN")
        i = first_crossed(lo, hi)
        if i is not None:
            raise TaskDefinitionError(
                f"{self.name!r}: on axis {'xyz'[i]}, lower {lo[i]:.6g} > upper {hi[i]:.6g} (m)"
            )
        self.lower, self.upper = lo, hi

    def compute_inequality(self, configuration: AnyConfiguration, dt: float) -> InequalityRows:
        c = configuration.get_com_in_world()
        k = self.gain / dt
        with np.errstate(invalid="ignore"):
            lo = np.where(np.isfinite(self.lower), k * (self.lower - c), -np.inf)
            hi = np.where(np.isfinite(self.upper), k * (self.upper - c), np.inf)
        return InequalityRows(
            configuration.get_com_jacobian().copy(), lo, hi, self.row_costs(3), self.name
        )
