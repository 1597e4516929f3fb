"""Base class of scalar cost functions ``H(q)`` used as secondary objectives."""

from __future__ import annotations

import functools
from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import Any, TypeVar, cast

import numpy as np

from ..configuration import AnyConfiguration, Configuration, as_configuration

_M = TypeVar("_M", bound=Callable[..., Any])


def accepts_plain_q(method: _M) -> _M:
    """Let a cost method take a plain joint vector ``q`` where it takes a configuration.

    A cost that needs no robot (a function ``J(q)``, explicit joint limits) is
    then usable as ``cost.value(q)``; one that needs a model still raises, saying so.
    """
    if getattr(method, "_accepts_plain_q", False):
        return method

    @functools.wraps(method)
    def wrapper(self: Any, configuration: Any, *args: Any, **kwargs: Any) -> Any:
        return method(self, as_configuration(configuration), *args, **kwargs)

    wrapper._accepts_plain_q = True  # type: ignore[attr-defined]
    return wrapper  # type: ignore[return-value]


class Cost(ABC):
    """A scalar ``H(q)`` with a gradient in the tangent space (size nv).

    ``value`` and ``gradient`` (of every subclass, a user's own included) take a
    :class:`~taskqp.Configuration` or, for a cost that needs no robot, a plain
    joint vector ``q``.
    """

    name: str = ""

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        for name in ("value", "gradient"):
            method = cls.__dict__.get(name)
            if callable(method) and not getattr(method, "__isabstractmethod__", False):
                setattr(cls, name, accepts_plain_q(method))

    @abstractmethod
    def value(self, configuration: AnyConfiguration) -> float:
        """``H(q)``."""

    @abstractmethod
    def gradient(self, configuration: AnyConfiguration) -> np.ndarray:
        """``∇H(q)`` (nv): ``dH(q ⊕ δ)/dδ`` at δ = 0."""

    @accepts_plain_q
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
    return cast(Any, type(configuration))(configuration.q)


def _plus(configuration: AnyConfiguration, q: np.ndarray, step: np.ndarray) -> np.ndarray:
    if isinstance(configuration, Configuration):
        import pinocchio as pin

        return pin.integrate(configuration.model, q, step)
    return q + step
