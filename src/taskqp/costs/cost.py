"""Base class of scalar cost functions ``H(q)`` used as secondary objectives."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from ..configuration import AnyConfiguration, Configuration


class Cost(ABC):
    """A scalar ``H(q)`` with a gradient in the tangent space (size nv)."""

    name: str = ""

    @abstractmethod
    def value(self, configuration: AnyConfiguration) -> float:
        """``H(q)``."""

    @abstractmethod
    def gradient(self, configuration: AnyConfiguration) -> np.ndarray:
        """``∇H(q)`` (nv): ``dH(q ⊕ δ)/dδ`` at δ = 0."""

    def finite_difference_gradient(
        self, configuration: AnyConfiguration, delta: float = 1e-6, central: bool = True
    ) -> np.ndarray:
        """Gradient by finite differences along each tangent direction (for checks)."""
        q = configuration.q
        grad = np.zeros(configuration.nv)
        probe = _probe(configuration)
        for i in range(configuration.nv):
            step = np.zeros(configuration.nv)
            step[i] = delta
            probe.update(_plus(configuration, q, step))
            hi = self.value(probe)
            if central:
                probe.update(_plus(configuration, q, -step))
                grad[i] = (hi - self.value(probe)) / (2 * delta)
            else:
                probe.update(q)
                grad[i] = (hi - self.value(probe)) / delta
        return grad

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


def _probe(configuration: AnyConfiguration) -> AnyConfiguration:
    if isinstance(configuration, Configuration):
        return Configuration(configuration.robot, configuration.q)
    return type(configuration)(configuration.q)


def _plus(configuration: AnyConfiguration, q: np.ndarray, step: np.ndarray) -> np.ndarray:
    if isinstance(configuration, Configuration):
        import pinocchio as pin

        return pin.integrate(configuration.model, q, step)
    return q + step
