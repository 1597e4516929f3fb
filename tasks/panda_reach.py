"""Panda (fingers locked): the hand draws a circle, then jumps between random reachable poses.

Level 1 is the hand pose (``panda_hand_tcp``); level 2 a posture task and
the joint-limit cost. Joint position and velocity limits are hard. The jumps
ask for far more speed than the joints have: the QP formulations saturate at
the velocity limits, the closed form (which ignores them) does not.

Run: ``taskqp run tasks/panda_reach.py --method lexicographic --solver daqp``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

import taskqp as tq
from taskqp.scenario.helpers import circle_point, hard_limits, track_point

HAND = "panda_hand_tcp"


def random_reachable_poses(
    robot: tq.Robot, count: int, seed: int = 7, spread: float = 0.5, margin: float = 0.1
) -> list[pin.SE3]:
    """Hand poses of random configurations near the reference posture.

    Each joint moves uniformly within ``±spread`` rad of ``q0``, kept ``margin``
    (a fraction of its range) inside its limits, so that every pose is
    reachable and a local controller can get there from the previous one.
    """
    rng = np.random.default_rng(seed)
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    inset = margin * (hi - lo)
    cfg = tq.Configuration(robot)
    poses = []
    for _ in range(count):
        q = robot.q0 + rng.uniform(-spread, spread, robot.nq)
        cfg.update(np.clip(q, lo + inset, hi - inset))
        poses.append(cfg.get_transform_frame_to_world(HAND))
    return poses


def build(
    steps: int = 600, dt: float = 0.01, radius: float = 0.12, period: float = 3.0
) -> tq.Scenario:
    """Circle for the first half of the run, then a new random pose every second."""
    robot = tq.Robot.from_example("panda")
    cfg = tq.Configuration(robot)
    hand = tq.FrameTask(HAND, position_cost=1.0, orientation_cost=0.5, gain=0.5, name="hand")
    hand.set_target_from_configuration(cfg)
    home = hand.target.copy()
    center = home.translation - np.array([0.0, radius, 0.0])
    # Small costs at level 2: they set the weighted QP's trade-off against the hand;
    # the hierarchy only sees their ratio.
    posture = tq.PostureTask(cost=0.01, gain=0.1)
    joint_limits = tq.GradientTask(
        [(1.0, tq.JointLimitCost())], alpha=0.5, cost=0.1, name="joint-limit cost"
    )
    switch = 0.5 * steps * dt
    jumps = random_reachable_poses(robot, count=max(1, int(np.ceil(steps * dt - switch))))

    def update(t: float, c: tq.Configuration) -> None:
        if t < switch:
            p, dp = circle_point(center, radius, period, t, axes=(1, 2))
            hand.set_target(home)
            track_point(hand, c, p, dp)
        else:
            # the run's end (t = steps·dt) keeps the last target rather than starting a new one
            hand.set_target(jumps[min(int(t - switch), len(jumps) - 1)])
            hand.set_feedforward(None)

    return tq.Scenario(
        name="panda_reach",
        robot=robot,
        levels=[[hand], [posture, joint_limits]],
        level_names=["hand", "posture + joint limits"],
        dt=dt,
        steps=steps,
        limits=hard_limits(),
        update=update,
        methods=("lexicographic", "weighted", "nullspace"),
        description=(
            f"Panda hand on a {radius * 100:.0f} cm circle, then jumps between random reachable "
            "poses; hard position and velocity limits"
        ),
    )
