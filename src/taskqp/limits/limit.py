"""Base class of hard limits: bounds on the joint velocity ``v`` at the configuration."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import numpy as np
import pinocchio as pin

from ..configuration import AnyConfiguration
from ..exceptions import LimitError
from ..robot import Robot


def reject_model(value: Any, owner: str, spelling: str) -> None:
    """Refuse a model where a number is expected: Pink's limits take the model first."""
    if isinstance(value, (pin.Model, pin.Data, Robot)):
        raise LimitError(
            f"{owner} takes no model (Pink's {owner}(model, ...) does): taskqp's limits read "
            f"the model from the configuration at each solve. Write {spelling}"
        )


class Limit(ABC):
    """A hard box ``lower ≤ v ≤ upper`` (size nv, ±inf where free) from the configuration."""

    name: str = ""

    @abstractmethod
    def compute_bounds(
        self, configuration: AnyConfiguration, dt: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(lower, upper)`` on ``v`` (rad/s or m/s), each of size nv."""
