"""A planar chain of revolute joints built in code: the model of :meth:`taskqp.Robot.planar`."""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def planar_chain(
    lengths: np.ndarray,
    q_min: np.ndarray,
    q_max: np.ndarray,
    v_max: np.ndarray,
    floating_base: bool = False,
) -> pin.Model:
    """The ``pin.Model`` of ``len(lengths)`` revolute joints about z, links along x at q = 0.

    One entry per link: its length (m), its joint's limits (rad) and velocity limit
    (rad/s). See :meth:`taskqp.Robot.planar` for the frames it names.
    """
    n = len(lengths)
    model = pin.Model()
    model.name = f"planar_{n}"
    parent = 0
    if floating_base:
        parent = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "root_joint")
    placement = pin.SE3.Identity()
    for i in range(n):
        jid = model.addJoint(
            parent,
            pin.JointModelRZ(),
            placement,
            f"joint{i + 1}",
            np.array([1e3]),
            np.array([v_max[i]]),
            np.array([q_min[i]]),
            np.array([q_max[i]]),
        )
        model.appendBodyToJoint(jid, _rod(lengths[i]), pin.SE3.Identity())
        model.addFrame(pin.Frame(f"link{i + 1}", jid, pin.SE3.Identity(), pin.FrameType.BODY))
        placement = pin.SE3(np.eye(3), np.array([lengths[i], 0.0, 0.0]))
        parent = jid
    model.addFrame(pin.Frame("end_effector", parent, placement, pin.FrameType.OP_FRAME))
    return model


def _rod(length: float) -> pin.Inertia:
    """A thin rod of unit mass along x, from its joint: so the CoM is defined."""
    inertia = pin.Inertia.FromCylinder(1.0, 0.02, length)
    return pin.Inertia(inertia.mass, np.array([length / 2, 0.0, 0.0]), inertia.inertia)
