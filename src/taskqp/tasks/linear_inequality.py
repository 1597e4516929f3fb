"""Constant inequality rows ``lower ≤ A v ≤ upper``."""

from __future__ import annotations

import numpy as np

from .._validation import as_finite_matrix, first_crossed
from ..configuration import AnyConfiguration
from ..exceptions import NonFiniteError, ShapeError, TaskDefinitionError
from .task import InequalityRows, InequalityTask


def _bound(value: np.ndarray | float | None, m: int, default: float, label: str) -> np.ndarray:
    if value is None:
        return np.full(m, default)
    arr = (
        np.broadcast_to(np.asarray(value, dtype=float), (m,)).copy()
        if np.ndim(value) == 0
        else np.asarray(value, dtype=float).reshape(-1)
    )
    if arr.size != m:
        raise ShapeError(f"{label} has {arr.size} entries for {m} rows")
    if np.any(np.isnan(arr)):
        raise NonFiniteError(f"{label} holds NaN")
    return arr


class LinearInequalityTask(InequalityTask):
    """Rows ``lower ≤ A v ≤ upper`` that do not depend on the configuration.

    Args:
        A: Matrix (m x nv).
        lower: Lower bounds (m or scalar; -inf for none), in the units of ``A v``.
        upper: Upper bounds (m or scalar; +inf for none).
        cost: Cost of each row's slack when used as a soft priority level.
    """

    def __init__(
        self,
        A: np.ndarray,
        lower: np.ndarray | float | None = None,
        upper: np.ndarray | float | None = None,
        cost: float | np.ndarray = 1.0,
        name: str | None = None,
    ) -> None:
        super().__init__(cost, name or "linear_inequality")
        self.A = as_finite_matrix(A, f"A of {self.name!r}")
        m = self.A.shape[0]
        self.lower = _bound(lower, m, -np.inf, f"lower of {self.name!r}")
        self.upper = _bound(upper, m, np.inf, f"upper of {self.name!r}")
        i = first_crossed(self.lower, self.upper)
        if i is not None:
            raise TaskDefinitionError(
                f"{self.name!r}: row {i} has lower {self.lower[i]:.6g} > upper "
                f"{self.upper[i]:.6g}; swap or fix the bounds"
            )

    def compute_inequality(self, configuration: AnyConfiguration, dt: float) -> InequalityRows:
        return InequalityRows(
            self.A, self.lower, self.upper, self.row_costs(self.A.shape[0]), self.name
        )
