"""Panda (fingers locked): the hand is sent behind a ball, then across and into a table.

Hierarchy:

- hard constraints: collision avoidance (self-collision, the ball, the table
  top as a half-space), a velocity damper keeping every pair at least
  ``safety`` m apart;
- level 1: the hand position (``panda_hand_tcp``), orientation softly;
- level 2: a posture task and the joint-limit cost.

The targets are chosen so that reaching them exactly would collide: the first
is behind the ball (the hand must stop in front of it or go around), the
next ones are under the table top (the hand slides on the table, ``safety``
above it). Joint position and velocity limits are hard.

The summary's "smallest distance" is over every checked pair at each step;
it must not go below ``safety − 1 mm``. ``--param collision=False`` runs the
same scene without the constraint: the hand then passes through the ball and
the table, and the smallest distance goes negative.

Run: ``taskqp run tasks/panda_obstacle.py --method lexicographic --solver daqp``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

import taskqp as tq
from taskqp.scenario.helpers import hard_limits

HAND = "panda_hand_tcp"
#: The distance between shapes may go at most this far below the safety distance (m).
SLACK = 1e-3


def build(
    steps: int = 800,
    dt: float = 0.01,
    collision: bool = True,
    safety: float = 0.02,
    influence: float = 0.08,
    gain: float = 3.0,
) -> tq.Scenario:
    """Targets change every ``steps·dt/4`` s: behind the ball, then three under the table top.

    ``gain`` (m/s) is half its largest stable value ``(influence − safety)/dt``: the
    larger it is, the less a pair's distance sags below ``safety`` under motion the
    first-order damper does not predict (a box corner turning over the table).
    """
    robot = tq.Robot.from_example("panda")
    cfg = tq.Configuration(robot)
    home = cfg.get_transform_frame_to_world(HAND)
    h = home.translation
    ball = tq.Sphere(h + np.array([0.12, 0.0, -0.04]), 0.06, name="ball")
    table = tq.HalfSpace(offset=0.05, name="table")  # table top 5 cm above the base
    avoid = tq.CollisionAvoidanceTask(
        obstacles=[ball, table],
        self_collision=True,
        safety_distance=safety,
        influence_distance=influence,
        gain=gain,
        name="collision",
    )
    hand = tq.FrameTask(HAND, home, position_cost=1.0, orientation_cost=0.1, gain=0.3, name="hand")
    posture = tq.PostureTask(cost=0.01, gain=0.1)
    joint_limits = tq.GradientTask(
        [(1.0, tq.JointLimitCost())], alpha=0.5, cost=0.1, name="joint-limit cost"
    )
    goals = [
        h + np.array([0.30, 0.0, -0.08]),  # behind the ball
        np.array([0.55, 0.25, 0.0]),  # under the table top
        np.array([0.35, -0.30, 0.0]),
        np.array([0.60, 0.0, 0.0]),
    ]
    period = steps * dt / len(goals)

    def update(t: float, c: tq.Configuration) -> None:
        goal = goals[min(int(t / period), len(goals) - 1)]
        hand.set_target(pin.SE3(home.rotation, goal))

    # Without the constraint the distance is only reported (signed; the floor −inf holds).
    floor = safety - SLACK if collision else -np.inf
    metric = tq.Metric("smallest distance", "m", avoid.min_distance, floor=floor)
    return tq.Scenario(
        name="panda_obstacle",
        robot=robot,
        levels=[[hand], [posture, joint_limits]],
        level_names=["hand", "posture + joint limits"],
        constraints=[avoid] if collision else [],
        dt=dt,
        steps=steps,
        limits=hard_limits(),
        update=update,
        methods=("lexicographic", "weighted"),
        metrics=[metric],
        description=(
            f"Panda hand sent behind a ball and under a table top; collision avoidance "
            f"{'on' if collision else 'OFF'} (safety {safety * 1e3:.0f} mm)"
        ),
    )
