"""Independent checks of an IK answer: Pinocchio's own FK, a rotation angle, the limits."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

import taskqp as tq
from taskqp import ik


def fk(robot: tq.Robot, q: np.ndarray, frame: str) -> pin.SE3:
    """The frame's pose by Pinocchio directly (fresh data: nothing shared with the solver)."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    return data.oMf[robot.model.getFrameId(frame)].copy()


def rotation_angle(R: np.ndarray) -> float:
    """Angle of a rotation matrix from its trace (not from the log the solvers use)."""
    return float(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)))


def within_limits(robot: tq.Robot, q: np.ndarray) -> bool:
    """True if every bounded joint of ``q`` is within the model's limits (to 1e-9)."""
    model = robot.model
    iq, _, _ = ik.sampling.bounded_joints(robot)
    lo, hi = model.lowerPositionLimit[iq], model.upperPositionLimit[iq]
    return bool(np.all(q[iq] >= lo - 1e-9) and np.all(q[iq] <= hi + 1e-9))
