"""Talos: the hands are sent across each other in front of the torso; self-collision holds them.

Hierarchy (first the most important):

- hard constraints: both soles stay where they are, and self-collision
  avoidance (887 pairs of the URDF's collision meshes, as convex hulls, after
  the SRDF's disabled pairs): every pair stays at least ``safety`` m apart;
- level 1: the centre of mass stays inside a box over the feet;
- level 2: each gripper goes to a point on the *other* side of the torso, in
  front of the chest, so that the arms would cross through each other;
- level 3: the torso keeps its orientation;
- level 4: posture and the joint-limit cost.

The summary's "smallest distance" is over every self-collision pair at each
step; it must not go below ``safety − 1 mm``. ``--param collision=False``
runs the same scene without the constraint: the arms then pass through each
other and the smallest distance goes negative.

Run: ``taskqp run tasks/talos_self_collision.py --method lexicographic --solver kernel``.
"""

from __future__ import annotations

import numpy as np

import taskqp as tq
from taskqp.scenario.helpers import hard_limits

SOLES = ("left_sole_link", "right_sole_link")
HANDS = ("gripper_left_base_link", "gripper_right_base_link")
TORSO = "torso_2_link"
#: The distance between shapes may go at most this far below the safety distance (m).
SLACK = 1e-3


def _support_box(cfg: tq.Configuration, margin: float = 0.03) -> tuple[np.ndarray, np.ndarray]:
    """Axis-aligned box over both soles (Talos' soles span ±0.1 m in x about the ankle)."""
    left = cfg.get_transform_frame_to_world(SOLES[0]).translation
    right = cfg.get_transform_frame_to_world(SOLES[1]).translation
    com = cfg.get_com_in_world()
    lower = np.array([min(left[0], right[0]) - 0.1 + margin, right[1] + margin, com[2] - 0.2])
    upper = np.array([max(left[0], right[0]) + 0.1 - margin, left[1] - margin, com[2] + 0.2])
    return lower, upper


def build(
    steps: int = 600,
    dt: float = 0.005,
    collision: bool = True,
    safety: float = 0.01,
    influence: float = 0.05,
    gain: float = 6.0,
    cross: float = 0.08,
) -> tq.Scenario:
    """Each gripper's target is ``cross`` m past the torso's mid-plane, 0.35 m in front of it.

    ``gain`` (m/s) is 3/4 of its largest stable value ``(influence − safety)/dt``.
    """
    robot = tq.Robot.from_example("talos")
    cfg = tq.Configuration(robot)
    soles = [tq.FrameTask(f, gain=1.0, name=f.replace("_link", "")) for f in SOLES]
    for sole in soles:
        sole.set_target_from_configuration(cfg)
    avoid = tq.CollisionAvoidanceTask(
        self_collision=True,
        safety_distance=safety,
        influence_distance=influence,
        gain=gain,
        name="self-collision",
    )
    lower, upper = _support_box(cfg)
    com_box = tq.ComBoxTask(lower, upper, gain=0.5, cost=10.0, name="CoM in support box")
    torso_pose = cfg.get_transform_frame_to_world(TORSO)
    hands = []
    for frame, name, side in zip(HANDS, ("left hand", "right hand"), (-1.0, 1.0), strict=True):
        hand = tq.FrameTask(frame, position_cost=1.0, orientation_cost=0.0, gain=0.05, name=name)
        target = cfg.get_transform_frame_to_world(frame)
        # Left hand (y > 0) to the right of the mid-plane, right hand to the left.
        target.translation = torso_pose.translation + np.array([0.35, side * cross, 0.0])
        hand.set_target(target)
        hands.append(hand)
    torso = tq.FrameTask(TORSO, position_cost=0.0, orientation_cost=1.0, gain=0.5, name="torso")
    torso.set_target_from_configuration(cfg)
    posture = tq.PostureTask(cost=0.01, gain=0.1)
    joint_limits = tq.GradientTask(
        [(1.0, tq.JointLimitCost())], alpha=0.2, cost=0.1, name="joint-limit cost"
    )
    floor = safety - SLACK if collision else -np.inf
    return tq.Scenario(
        name="talos_self_collision",
        robot=robot,
        levels=[[com_box], hands, [torso], [posture, joint_limits]],
        level_names=["CoM box", "hands", "torso", "posture + joint limits"],
        constraints=[*soles, avoid] if collision else soles,
        dt=dt,
        steps=steps,
        limits=hard_limits(),
        methods=("lexicographic", "weighted"),
        metrics=[tq.Metric("smallest distance", "m", avoid.min_distance, floor=floor)],
        description=(
            f"Talos: the hands cross in front of the torso; self-collision avoidance "
            f"{'on' if collision else 'OFF'} (safety {safety * 1e3:.0f} mm)"
        ),
    )
