"""A robot's coupled mimic joints as hard constraints, added to every layout made for it.

A robot whose mimic joints are joints of their own (``robot.mimic_mode ==
"coupling"``, :mod:`taskqp.mimic`) must keep ``q[joint] − multiplier ·
q[primary] = offset`` whatever the stack asks. The layout is the one place a
stack, its constraints and its limits become rows, for every formulation (the
Python ones, the compiled kernel's and the closed form), and the first place
that sees the robot: so it appends one hard :class:`~taskqp.JointCouplingTask`
per mimic joint to the user's constraints. Their gain is 1: the relation is
linear in ``q``, so one step puts a joint that is off it (a start that breaks
it) back on it exactly.
"""

from __future__ import annotations

from typing import Any

from ..tasks.joint_coupling import JointCouplingTask

#: Name prefix of the coupling tasks, as reports show them.
PREFIX = "mimic"


def coupling_constraints(configuration: Any) -> list[JointCouplingTask]:
    """One hard coupling task per coupled mimic joint of ``configuration``'s robot."""
    robot = getattr(configuration, "robot", None)
    mimics = getattr(robot, "couplings", ())
    return [
        JointCouplingTask(
            [m.joint, m.primary],
            [1.0, -m.multiplier],
            offset=m.offset,
            name=f"{PREFIX} {m.joint}",
        )
        for m in mimics
    ]
