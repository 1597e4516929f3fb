"""Posture task: joints toward a reference configuration."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .._validation import as_finite_vector, keyword_only
from ..configuration import AnyConfiguration, Configuration
from ..exceptions import ConfigurationError
from ._pink_names import PinkName
from .task import Task


class PostureTask(Task):
    """Drive the joints toward ``target``.

    Error ``q ⊖ q_target`` (pin.difference, rad) on the actuated joints only
    when the robot floats (the free-flyer's six rows are left out unless
    ``include_floating_base=True``).

    Every argument is keyword-only: Pink's ``PostureTask(cost)`` takes the
    cost first, which here would be read as the target.

    Args:
        target: Target configuration (nq; rad for revolute joints), default the
            robot's reference ``q0``. Checked against the robot at first use: a
            revolute joint more than a turn outside its limits (degrees, most
            often) is refused.
        cost: Cost per row, a scalar or one per actuated velocity index.
        gain: Fraction of the error removed per step, in [0, 1].
        include_floating_base: Also pull the free-flyer toward the target.
    """

    #: Pink's name of :attr:`target`; refused with the taskqp spelling.
    target_q = PinkName("target", "set_target(q)")

    @keyword_only(
        0,
        "PostureTask(cost, lm_damping, gain)",
        "PostureTask(target=q) for a target configuration, PostureTask(cost=...) for a cost "
        "(Pink's first argument)",
    )
    def __init__(
        self,
        *,
        target: np.ndarray | None = None,
        cost: float | np.ndarray = 1.0,
        gain: float = 1.0,
        include_floating_base: bool = False,
        name: str | None = None,
    ) -> None:
        super().__init__(cost, gain, name or "posture")
        self.target: np.ndarray | None = None
        self.include_floating_base = include_floating_base
        # (model, target) whose target passed check_q: validated once, not every step.
        self._checked: tuple[object, np.ndarray] | None = None
        # (model, include_floating_base) -> (indices, constant Jacobian or None).
        self._selection_key: tuple[object, bool] | None = None
        self._selection: tuple[np.ndarray, np.ndarray | None] | None = None
        if target is not None:
            self.set_target(target)

    def set_target(self, target: np.ndarray) -> None:
        """Set the target configuration (size nq; a private copy is kept).

        Finiteness is checked here; the size and unit quaternions against the
        robot on first use with each model (the task does not know the robot
        before that).
        """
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

    def _checked_target(self, configuration: Configuration) -> np.ndarray:
        """The target, validated against the configuration's model once per (model, target)."""
        target = self._target(configuration)
        if target is configuration.robot.q0:  # q0 was validated with the robot
            return target
        checked = self._checked
        if checked is None or checked[0] is not configuration.model or checked[1] is not target:
            try:
                configuration.check_q(target, "target")
            except ConfigurationError as exc:
                raise ConfigurationError(
                    f"PostureTask {self.name!r}: its target does not fit the robot: {exc}; "
                    "set it with PostureTask(target=q) or set_target(q), q of size nq in rad"
                ) from exc
            self._checked = (configuration.model, target)
        return target

    def _selected(self, configuration: Configuration) -> tuple[np.ndarray, np.ndarray | None]:
        """Selected tangent indices, and the Jacobian when it does not depend on q.

        ``d(q ⊖ q*)/dq`` is block diagonal per joint, and a joint with one
        configuration and one velocity entry (revolute, prismatic) has the block
        1. When every selected joint is of that kind the Jacobian is the
        constant selection matrix, built once per model (read-only: it is shared
        between steps).
        """
        model = configuration.model
        key = (model, self.include_floating_base)
        if (
            self._selection_key is None
            or self._selection_key[0] is not model
            or (self._selection_key[1] != self.include_floating_base)
        ):
            idx = self._indices(configuration)
            selected = set(idx.tolist())
            one_dof = all(
                model.joints[j].nq == 1 and model.joints[j].nv == 1
                for j in range(1, model.njoints)
                if model.joints[j].nv and model.joints[j].idx_v in selected
            )
            jacobian = None
            if one_dof:
                jacobian = np.eye(configuration.nv)[idx]
                jacobian.setflags(write=False)
            self._selection = (idx, jacobian)
            self._selection_key = key
        return self._selection  # type: ignore[return-value]  # set above on a first call

    def compute_error(self, configuration: AnyConfiguration) -> np.ndarray:
        """``q ⊖ q_target`` on the selected joints (rad)."""
        if isinstance(configuration, Configuration):
            target = self._checked_target(configuration)
            idx = self._selected(configuration)[0]
            return pin.difference(configuration.model, target, configuration._q)[idx]
        return configuration.difference(self._target(configuration))[self._indices(configuration)]

    def compute_jacobian(self, configuration: AnyConfiguration) -> np.ndarray:
        if isinstance(configuration, Configuration):
            target = self._checked_target(configuration)
            idx, constant = self._selected(configuration)
            if constant is not None:
                return constant
            full = pin.dDifference(configuration.model, target, configuration._q, pin.ARG1)
            return full[idx]
        return np.eye(configuration.nv)[self._indices(configuration)]
