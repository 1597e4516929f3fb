"""Base class of hard limits: bounds on the joint velocity ``v`` at the configuration."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, ClassVar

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
    """A hard box ``lower ≤ v ≤ upper`` (size nv, ±inf where free) from the configuration.

    The one method a limit provides is :meth:`compute_bounds`. The rest of the
    interface has defaults a limit overrides when it needs them: its
    :attr:`precedence` in :func:`~taskqp.limits.velocity_box`'s rule, the
    velocity it is told after each solve (:meth:`set_previous_velocity`, what an
    acceleration limit remembers), :meth:`reset` and :meth:`outside_range`.
    ``Solver(limits=...)`` takes instances of this class only.
    """

    #: Label used in messages and in the box's sources ("" for the class name).
    name: str = ""
    #: Rank in the box's precedence rule (0 highest): velocity 0, acceleration 1,
    #: configuration and any other limit 2. See :mod:`taskqp.limits.box`.
    precedence: ClassVar[int] = 2
    #: True if :meth:`compute_bounds` returns new float arrays at every call, which
    #: the box may then keep without copying them.
    fresh_bounds: ClassVar[bool] = False

    @abstractmethod
    def compute_bounds(
        self, configuration: AnyConfiguration, dt: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(lower, upper)`` on ``v`` (rad/s or m/s), each of size nv."""

    def set_previous_velocity(self, v: np.ndarray) -> None:  # noqa: B027 (optional hook)
        """The velocity (size nv, rad/s or m/s) applied during the last control period.

        :class:`~taskqp.Solver` calls it after every solve; a limit that does not
        depend on the past (the default) ignores it.
        """

    def reset(self) -> None:  # noqa: B027 (optional hook)
        """Forget what earlier steps left behind (:meth:`taskqp.Solver.reset` calls it)."""

    def outside_range(self, configuration: AnyConfiguration) -> list[str]:
        """Joints the configuration has outside this limit's range, as readable entries.

        Empty by default: only a limit on positions has a range to be outside of.
        """
        return []
