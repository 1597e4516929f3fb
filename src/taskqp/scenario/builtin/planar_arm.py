"""Default scenario: a planar 4-link arm draws a circle with its tip.

The textbook setting: the end-effector position is the primary task, and
the joint-limit and posture gradients act in its null space (Liégeois 1977).
The arm is built in code, so this scenario needs no files.
"""

from __future__ import annotations

import numpy as np

from ...configuration import Configuration
from ...costs import JointLimitCost, PostureCost
from ...robot import Robot
from ...tasks import FrameTask, GradientTask
from ..helpers import circle_point, hard_limits, track_point
from ..model import Scenario


def build(
    n_links: int = 4,
    link_length: float = 0.5,
    radius: float = 0.35,
    period: float = 4.0,
    steps: int = 400,
    dt: float = 0.01,
) -> Scenario:
    """Planar arm, tip on a circle through its start point (radius m, period s)."""
    robot = Robot.planar(n_links=n_links, link_length=link_length)
    q_init = np.resize(np.array([0.3, 0.6, 0.5, 0.4]), n_links)
    cfg = Configuration(robot, q_init)
    tip = FrameTask("end_effector", position_cost=1.0, orientation_cost=0.0, gain=0.5, name="tip")
    tip.set_target_from_configuration(cfg)
    start = tip.target_or_raise().translation.copy()
    inward = start / np.linalg.norm(start)
    center = start - radius * inward
    phase = float(np.arctan2(inward[1], inward[0]))
    comfort = GradientTask(
        [(1.0, JointLimitCost()), (0.3, PostureCost(q_ref=np.zeros(n_links)))],
        alpha=0.2,
        name="joint limits + posture",
    )

    def update(t: float, c: Configuration) -> None:
        p, dp = circle_point(center, radius, period, t, phase=phase)
        track_point(tip, c, p, dp, free_orientation=True)

    return Scenario(
        name="planar_arm",
        robot=robot,
        levels=[[tip], [comfort]],
        level_names=["tip", "comfort"],
        q_init=q_init,
        dt=dt,
        steps=steps,
        limits=hard_limits(),
        update=update,
        methods=("lexicographic", "nullspace", "weighted"),
        description=(
            f"{n_links}-link planar arm: tip on a {radius * 100:.0f} cm circle every "
            f"{period:.0f} s; joint-limit and posture gradients in its null space"
        ),
    )
