"""Damping task: prefer small joint velocities."""

from __future__ import annotations

import numpy as np

from ..configuration import AnyConfiguration
from .task import Task


class DampingTask(Task):
    """Rows ``v ≈ 0`` on the actuated joints (all joints if ``include_floating_base``).

    Args:
        cost: Cost per row, a scalar or one per selected index (per rad/s).
    """

    def __init__(
        self,
        cost: float | np.ndarray = 1.0,
        include_floating_base: bool = False,
        name: str | None = None,
    ) -> None:
        super().__init__(cost, 0.0, name or "damping")
        self.include_floating_base = include_floating_base

    def _indices(self, configuration: AnyConfiguration) -> np.ndarray:
        if self.include_floating_base:
            return np.arange(configuration.nv)
        return configuration.actuated_velocity_indices()

    def compute_error(self, configuration: AnyConfiguration) -> np.ndarray:
        return np.zeros(self._indices(configuration).size)

    def compute_jacobian(self, configuration: AnyConfiguration) -> np.ndarray:
        return np.eye(configuration.nv)[self._indices(configuration)]
