"""Joints driven into their limits on purpose: the closed form breaks them, the QP holds them.

A planar 3-link arm with joints limited to ±1.2 rad is asked to bring its tip
close to its base, which needs the elbows folded further than their limits
allow. The closed-form law realises the tip task by folding past the limits;
the lexicographic QP stops each joint at its limit and leaves the rest of the
tip error (the best it can do within the limits). The target then goes back.
"""

from __future__ import annotations

import numpy as np

from ...configuration import Configuration
from ...costs import JointLimitCost
from ...robot import Robot
from ...tasks import FrameTask, GradientTask
from ..helpers import hard_limits, track_point
from ..model import Scenario

#: Joint range of the arm (rad).
Q_LIMIT = 1.2


def build(steps: int = 300, dt: float = 0.01, closest: float = 0.45) -> Scenario:
    """Tip target from its start to ``closest`` m from the base and back, over ``steps``."""
    robot = Robot.planar(n_links=3, link_length=0.5, q_min=-Q_LIMIT, q_max=Q_LIMIT)
    q_init = np.array([0.2, 0.5, 0.5])
    cfg = Configuration(robot, q_init)
    tip = FrameTask("end_effector", position_cost=1.0, orientation_cost=0.0, gain=0.5, name="tip")
    tip.set_target_from_configuration(cfg)
    start = tip.target_or_raise().translation.copy()
    goal = start * (closest / np.linalg.norm(start))
    duration = steps * dt
    comfort = GradientTask([(1.0, JointLimitCost())], alpha=0.2, name="joint-limit cost")

    def update(t: float, c: Configuration) -> None:
        # smooth there-and-back: s goes 0 → 1 → 0 over the run
        s = 0.5 - 0.5 * np.cos(2.0 * np.pi * min(t / duration, 1.0))
        ds = np.pi / duration * np.sin(2.0 * np.pi * min(t / duration, 1.0))
        track_point(tip, c, start + s * (goal - start), ds * (goal - start), free_orientation=True)

    return Scenario(
        name="joint_limits",
        robot=robot,
        levels=[[tip], [comfort]],
        level_names=["tip", "joint-limit cost"],
        q_init=q_init,
        dt=dt,
        steps=steps,
        limits=hard_limits(configuration_gain=0.5),
        update=update,
        methods=("lexicographic", "nullspace", "weighted"),
        description=(
            f"3-link planar arm, joints within ±{Q_LIMIT} rad, tip pulled to {closest} m from "
            "its base: reachable only past the limits"
        ),
    )
