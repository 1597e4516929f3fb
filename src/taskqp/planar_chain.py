"""A planar chain of revolute joints built in code: the model of :meth:`taskqp.Robot.planar`."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from .exceptions import ShapeError


def planar_chain(
    n_links: int = 3,
    link_length: float | Sequence[float] = 1.0,
    q_min: float | Sequence[float] = -np.pi * 0.75,
    q_max: float | Sequence[float] = np.pi * 0.75,
    v_max: float | Sequence[float] = 2.0,
    floating_base: bool = False,
) -> pin.Model:
    """The ``pin.Model`` of ``n_links`` revolute joints about z, links along x at q = 0.

    Lengths in m, joint limits in rad and rad/s, each a scalar or one per link (see
    :meth:`taskqp.Robot.planar` for the frames it names).
    """
    if int(n_links) < 1:
        raise ShapeError(f"a planar chain needs n_links >= 1, got {n_links}")
    n = int(n_links)
    lengths = np.broadcast_to(np.asarray(link_length, dtype=float), (n,)).copy()
    lo = np.broadcast_to(np.asarray(q_min, dtype=float), (n,))
    hi = np.broadcast_to(np.asarray(q_max, dtype=float), (n,))
    vm = np.broadcast_to(np.asarray(v_max, dtype=float), (n,))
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
            np.array([vm[i]]),
            np.array([lo[i]]),
            np.array([hi[i]]),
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
