"""Centre-of-mass position task."""

from __future__ import annotations

import numpy as np

from .._validation import as_finite_vector, keyword_only
from ..configuration import AnyConfiguration
from ..exceptions import TaskDefinitionError
from ._pink_names import PinkName
from .task import Task


class ComTask(Task):
    """Bring the centre of mass to a target position in the world frame.

    Error ``c(q) − c_target`` (3, m); Jacobian the CoM Jacobian (3 x nv).

    Args:
        target: Target CoM position in the world (3, m), or None until :meth:`set_target`.
        cost: Cost per axis (scalar or 3), per m.
        gain: Fraction of the error removed per step, in [0, 1].

    Every argument is keyword-only: Pink's ``ComTask(cost)`` takes the cost
    first, which here would be read as the target.
    """

    #: Pink's name of :attr:`target`; refused with the taskqp spelling.
    target_com = PinkName("target", "set_target(position)")

    @keyword_only(
        0,
        "ComTask(cost, lm_damping, gain)",
        "ComTask(target=[x, y, z]) for a target (m, world), ComTask(cost=...) for a cost "
        "(Pink's first argument)",
    )
    def __init__(
        self,
        *,
        target: np.ndarray | None = None,
        cost: float | np.ndarray = 1.0,
        gain: float = 1.0,
        name: str | None = None,
    ) -> None:
        super().__init__(cost, gain, name or "com")
        self.row_costs(3)  # one cost per axis or a scalar: refused here, not at the first solve
        self.target: np.ndarray | None = None
        if target is not None:
            self.set_target(target)

    def set_target(self, target: np.ndarray) -> None:
        """Set the target CoM position (3, m, world frame)."""
        self.target = as_finite_vector(target, f"target of {self.name!r}", 3)

    def set_target_from_configuration(self, configuration: AnyConfiguration) -> None:
        """Hold the CoM where it is now."""
        self.set_target(configuration.get_com_in_world())

    def compute_error(self, configuration: AnyConfiguration) -> np.ndarray:
        if self.target is None:
            raise TaskDefinitionError(
                f"CoM task {self.name!r} has no target; call set_target(position)"
            )
        return configuration.get_com_in_world() - self.target

    def compute_jacobian(self, configuration: AnyConfiguration) -> np.ndarray:
        return configuration.get_com_jacobian().copy()
