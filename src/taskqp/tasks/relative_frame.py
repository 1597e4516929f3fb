"""Pose of one frame in another: both hands on a box, a tool held relative to the torso."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .._validation import keyword_only
from ..configuration import AnyConfiguration
from ..kernel.se3 import jlog6, log6
from ._pink_names import PinkName
from .frame import FrameTask


class RelativeFrameTask(FrameTask):
    """Bring ``frame`` to a target pose expressed in the frame ``root``.

    With ``T_rel = T_root⁻¹ T_frame`` (``transform_frame_to_root``) the error is
    ``e = log6(T_target⁻¹ T_rel)`` (6; m, rad, in ``frame``'s axes) and its
    Jacobian ``Jlog6(T_target⁻¹ T_rel) (J_frame − Ad(T_rel⁻¹) J_root)`` with both
    frame Jacobians in their own axes: the body twist of ``T_rel`` is the
    frame's own twist less the root's, carried into the frame's axes. Moving
    both frames together changes nothing.

    ``frame``, ``root`` and ``target`` may be positional, the rest is keyword-only
    (Pink's third argument is the position cost).

    Args:
        frame: The frame placed.
        root: The frame the target is expressed in.
        target: ``transform_target_to_root`` (``pin.SE3``), or None until set.
        position_cost, orientation_cost, gain, lm_damping: As for :class:`FrameTask`.
    """

    #: Pink's name of :attr:`target`; refused with the taskqp spelling.
    transform_target_to_root = PinkName("target", "set_target(pose)")

    @keyword_only(
        3,
        "RelativeFrameTask(frame, root, position_cost, orientation_cost, lm_damping, gain)",
        "RelativeFrameTask(frame, root, target=pose, position_cost=1.0, orientation_cost=1.0)",
    )
    def __init__(
        self,
        frame: str,
        root: str,
        target: pin.SE3 | None = None,
        *,
        position_cost: float | np.ndarray = 1.0,
        orientation_cost: float | np.ndarray = 1.0,
        gain: float = 1.0,
        name: str | None = None,
        lm_damping: float = 0.0,
    ) -> None:
        self.root = root
        super().__init__(
            frame,
            target,
            position_cost=position_cost,
            orientation_cost=orientation_cost,
            gain=gain,
            name=name or f"relative:{frame}/{root}",
            lm_damping=lm_damping,
        )

    def set_target_from_configuration(self, configuration: AnyConfiguration) -> None:
        """Hold ``frame`` where it is now relative to ``root``."""
        self.set_target(configuration.get_transform(self.frame, self.root))

    def _compute_error_transform(self, configuration: AnyConfiguration) -> pin.SE3:
        target = self.target_or_raise()
        return target.actInv(configuration.get_transform(self.frame, self.root))

    def _jacobian_at(self, err: pin.SE3, configuration: AnyConfiguration) -> np.ndarray:
        relative = configuration.get_transform(self.frame, self.root)
        J_frame = configuration.get_frame_jacobian(self.frame, pin.LOCAL)
        J_root = configuration.get_frame_jacobian(self.root, pin.LOCAL)
        # Ad(T_rel⁻¹) maps the root's twist (root axes) into the frame's axes.
        return jlog6(err) @ (J_frame - relative.inverse().action @ J_root)

    def compute_error_and_jacobian(
        self, configuration: AnyConfiguration
    ) -> tuple[np.ndarray, np.ndarray]:
        err = self._compute_error_transform(configuration)
        return self._damped(log6(err), self._jacobian_at(err, configuration))

    def __repr__(self) -> str:
        return f"RelativeFrameTask({self.frame!r}, root={self.root!r}, gain={self.gain})"
