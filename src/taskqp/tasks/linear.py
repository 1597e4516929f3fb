"""Constant rows ``A v ≈ b``."""

from __future__ import annotations

import numpy as np

from .._validation import as_finite_matrix, as_finite_vector
from ..configuration import AnyConfiguration, as_configuration
from ..exceptions import ShapeError
from .task import Task, TaskRows


class LinearTask(Task):
    """Rows ``A v ≈ b`` that do not depend on the configuration.

    This is the textbook ``J θ̇ = ẋ`` with a given Jacobian and task velocity.

    Args:
        A: Matrix (m x nv).
        b: Right-hand side (m), in the units of ``A v``.
        cost: Cost per row (scalar or m).
    """

    def __init__(
        self, A: np.ndarray, b: np.ndarray, cost: float | np.ndarray = 1.0, name: str | None = None
    ) -> None:
        super().__init__(cost, 1.0, name or "linear")
        self.set_rows(A, b)

    def set_rows(self, A: np.ndarray, b: np.ndarray) -> None:
        """Replace the rows."""
        A = as_finite_matrix(A, f"A of {self.name!r}")
        b = as_finite_vector(b, f"b of {self.name!r}")
        if b.size != A.shape[0]:
            raise ShapeError(
                f"task {self.name!r}: A has {A.shape[0]} rows but b has {b.size} entries"
            )
        self.A, self.b = A, b

    def compute_error(self, configuration: AnyConfiguration) -> np.ndarray:
        """Not a feedback task: the 'error' is ``−b`` so that ``b = −e`` at gain/dt = 1."""
        return -self.b

    def compute_jacobian(self, configuration: AnyConfiguration) -> np.ndarray:
        return self.A

    def compute_rows(self, configuration: AnyConfiguration, dt: float) -> TaskRows:
        configuration = as_configuration(configuration)
        if self.A.shape[1] != configuration.nv:
            raise ShapeError(
                f"task {self.name!r} has {self.A.shape[1]} columns but the configuration has "
                f"nv={configuration.nv}"
            )
        return TaskRows(self.A, self.b, self.row_costs(self.A.shape[0]), self.name)
