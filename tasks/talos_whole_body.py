"""Talos whole body: feet fixed, CoM over the feet, both hands on moving targets.

Hierarchy (first the most important):

- hard constraints: both soles stay where they are (6 rows each);
- level 1: the centre of mass stays inside a box over the support polygon
  (an inequality level);
- level 2: both grippers follow circles (position, and orientation softly);
- level 3: the torso keeps its orientation;
- level 4: posture and the joint-limit cost.

Joint position and velocity limits are hard. Run it as a strict hierarchy
(``--method lexicographic``) or as one weighted QP (``--method weighted``);
the closed form cannot hold the CoM inequality and is not declared.

Run: ``taskqp run tasks/talos_whole_body.py --method lexicographic --solver daqp``.
"""

from __future__ import annotations

import numpy as np

import taskqp as tq
from taskqp.scenario.helpers import (
    circle_point,
    com_box_metric,
    frame_drift_metrics,
    hard_limits,
    track_point,
)

SOLES = ("left_sole_link", "right_sole_link")
HANDS = ("gripper_left_base_link", "gripper_right_base_link")
TORSO = "torso_2_link"
#: Soles must not move by more than this over a run (m and rad).
SOLE_TOLERANCE = 1e-6
#: The CoM may leave its box by at most this much (m).
COM_TOLERANCE = 1e-5


def support_box(cfg: tq.Configuration, margin: float = 0.03) -> tuple[np.ndarray, np.ndarray]:
    """Axis-aligned box over both soles, shrunk by ``margin`` (m), z free within ±0.2 m."""
    left = cfg.get_transform_frame_to_world(SOLES[0]).translation
    right = cfg.get_transform_frame_to_world(SOLES[1]).translation
    com = cfg.get_com_in_world()
    # Talos' soles are about 0.2 m long: ±0.1 m around the ankle in x.
    lower = np.array([min(left[0], right[0]) - 0.1 + margin, right[1] + margin, com[2] - 0.2])
    upper = np.array([max(left[0], right[0]) + 0.1 - margin, left[1] - margin, com[2] + 0.2])
    return lower, upper


def build(
    steps: int = 800,
    dt: float = 0.005,
    radius: float = 0.06,
    period: float = 4.0,
    reach: float = 0.01,
) -> tq.Scenario:
    """Hands on circles of ``radius`` m, one turn per ``period`` s.

    The circles' centres lie ``reach`` m in front of the hands' start (world x),
    so the run begins with a reach and the hands' errors first decrease.
    """
    robot = tq.Robot.from_example("talos")
    cfg = tq.Configuration(robot)
    soles = [tq.FrameTask(f, gain=1.0, name=f.replace("_link", "")) for f in SOLES]
    for sole in soles:
        sole.set_target_from_configuration(cfg)
    lower, upper = support_box(cfg)
    # cost 10: as a soft level of the weighted QP, leaving the box must outweigh the hands
    com_box = tq.ComBoxTask(lower, upper, gain=0.5, cost=10.0, name="CoM in support box")
    hands = [
        tq.FrameTask(f, position_cost=1.0, orientation_cost=0.2, gain=0.05, name=n)
        for f, n in zip(HANDS, ("left hand", "right hand"), strict=True)
    ]
    starts = []
    for hand in hands:
        hand.set_target_from_configuration(cfg)
        starts.append(hand.target.copy())
    torso = tq.FrameTask(TORSO, position_cost=0.0, orientation_cost=1.0, gain=0.5, name="torso")
    torso.set_target_from_configuration(cfg)
    # Small costs at the bottom: they set the weighted QP's trade-off against the
    # hands; the hierarchy only sees their ratio within level 4.
    posture = tq.PostureTask(cost=0.01, gain=0.1)
    joint_limits = tq.GradientTask(
        [(1.0, tq.JointLimitCost())], alpha=0.2, cost=0.1, name="joint-limit cost"
    )

    # Left hand circles in the sagittal plane (x, z), the right one in the frontal plane (y, z).
    forward = np.array([reach, 0.0, 0.0])
    centers = [
        starts[0].translation + forward - np.array([radius, 0.0, 0.0]),
        starts[1].translation + forward - np.array([0.0, radius, 0.0]),
    ]
    planes = [(0, 2), (1, 2)]

    def update(t: float, c: tq.Configuration) -> None:
        for hand, start, center, axes in zip(hands, starts, centers, planes, strict=True):
            p, dp = circle_point(center, radius, period, t, axes=axes)
            hand.set_target(start)
            track_point(hand, c, p, dp)

    # The box holds on the linearised CoM; 10 µm leaves room for the second-order rest.
    metrics = [com_box_metric(lower, upper, tolerance=COM_TOLERANCE)]
    for frame, label in zip(SOLES, ("left sole", "right sole"), strict=True):
        metrics += frame_drift_metrics(cfg, frame, label, SOLE_TOLERANCE, SOLE_TOLERANCE)

    return tq.Scenario(
        name="talos_whole_body",
        robot=robot,
        levels=[[com_box], hands, [torso], [posture, joint_limits]],
        level_names=["CoM box", "hands", "torso", "posture + joint limits"],
        constraints=soles,
        dt=dt,
        steps=steps,
        limits=hard_limits(),
        update=update,
        methods=("lexicographic", "weighted"),
        metrics=metrics,
        description=(
            f"Talos (38 DoF): soles fixed, CoM in a box over the feet, both hands on "
            f"{radius * 100:.0f} cm circles, torso upright; hard joint and velocity limits"
        ),
    )
