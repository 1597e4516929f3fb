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
        # (model, nv, include_floating_base) -> the constant selection rows, shared between steps.
        self._rows_key: tuple[object, int, bool] | None = None
        self._selection = np.zeros((0, 0))

    def _indices(self, configuration: AnyConfiguration) -> np.ndarray:
        if self.include_floating_base:
            return np.arange(configuration.nv)
        return configuration.actuated_velocity_indices()

    def _selected(self, configuration: AnyConfiguration) -> np.ndarray:
        """``I[idx]`` (read-only), built once per model and flag instead of every step."""
        key = (configuration.model, configuration.nv, self.include_floating_base)
        cached = self._rows_key
        if cached is None or cached[0] is not key[0] or cached[1:] != key[1:]:
            selection = np.eye(configuration.nv)[self._indices(configuration)]
            selection.setflags(write=False)
            self._selection, self._rows_key = selection, key
        return self._selection

    def compute_error(self, configuration: AnyConfiguration) -> np.ndarray:
        return np.zeros(self._selected(configuration).shape[0])

    def compute_jacobian(self, configuration: AnyConfiguration) -> np.ndarray:
        return self._selected(configuration)
