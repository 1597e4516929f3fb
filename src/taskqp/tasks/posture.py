"""Posture task: joints toward a reference configuration."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .._validation import as_finite_vector
from ..configuration import AnyConfiguration, Configuration
from .task import Task


class PostureTask(Task):
    """Drive the joints toward ``target``.

    Error ``q ⊖ q_target`` (pin.difference, rad) on the actuated joints only
    when the robot floats (the free-flyer's six rows are left out unless
    ``include_floating_base=True``).

    Args:
        target: Target configuration (nq), default the robot's reference ``q0``.
        cost: Cost per row, a scalar or one per actuated velocity index.
        gain: Fraction of the error removed per step.
        include_floating_base: Also pull the free-flyer toward the target.
    """

    def __init__(
        self,
        target: np.ndarray | None = None,
        cost: float | np.ndarray = 1.0,
        gain: float = 1.0,
        include_floating_base: bool = False,
        name: str | None = None,
    ) -> None:
        super().__init__(cost, gain, name or "posture")
        self.target: np.ndarray | None = None
        self.include_floating_base = include_floating_base
        if target is not None:
            self.set_target(target)

    def set_target(self, target: np.ndarray) -> None:
        """Set the target configuration (size nq)."""
        self.target = as_finite_vector(target, f"target of {self.name!r}")

    def set_target_from_configuration(self, configuration: AnyConfiguration) -> None:
        """Hold the current posture."""
        self.target = configuration.q

    def _indices(self, configuration: AnyConfiguration) -> np.ndarray:
        if self.include_floating_base:
            return np.arange(configuration.nv)
        return configuration.actuated_velocity_indices()

    def _target(self, configuration: AnyConfiguration) -> np.ndarray:
        if self.target is not None:
            return self.target
        if isinstance(configuration, Configuration):
            return configuration.robot.q0
        return np.zeros(configuration.nq)

    def compute_error(self, configuration: AnyConfiguration) -> np.ndarray:
        """``q ⊖ q_target`` on the selected joints (rad)."""
        return configuration.difference(self._target(configuration))[self._indices(configuration)]

    def compute_jacobian(self, configuration: AnyConfiguration) -> np.ndarray:
        idx = self._indices(configuration)
        if isinstance(configuration, Configuration):
            target = self._target(configuration)
            if target is not configuration.robot.q0:  # q0 was validated with the robot
                target = configuration.check_q(target)
            full = pin.dDifference(configuration.model, target, configuration._q, pin.ARG1)
            return full[idx]
        return np.eye(configuration.nv)[idx]
