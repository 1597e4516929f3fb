"""Base class of hard limits: bounds on the joint velocity ``v`` at the configuration."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from ..configuration import AnyConfiguration


class Limit(ABC):
    """A hard box ``lower ≤ v ≤ upper`` (size nv, ±inf where free) from the configuration."""

    name: str = ""

    @abstractmethod
    def compute_bounds(
        self, configuration: AnyConfiguration, dt: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(lower, upper)`` on ``v`` (rad/s or m/s), each of size nv."""
