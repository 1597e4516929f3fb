"""UR5 (6 DoF, non-redundant): the tool draws a circle whose far side is at the edge of reach.

With six joints and a six-row pose task there is no null space: the lower
levels have nothing to work with. At the far side of the circle the elbow
straightens (a singularity) and the target is briefly out of reach; the
closed form's damped inverse and the QPs' velocity limits must keep the
joint speeds bounded there. The ``elbow bend`` metric shows how close the arm
came to the singularity (0 rad = straight).

Run: ``taskqp compare tasks/ur5_circle.py``.
"""

from __future__ import annotations

import numpy as np

import taskqp as tq
from taskqp.scenario.helpers import hard_limits, track_point

TOOL = "tool0"
ELBOW = "elbow_joint"


def build(
    steps: int = 500, dt: float = 0.01, period: float = 5.0, stretch: float = 0.95
) -> tq.Scenario:
    """Circle in the vertical plane through the base axis and the tool.

    Args:
        stretch: Farthest point of the circle, as a fraction of the tool's
            distance from the shoulder at full extension.
    """
    robot = tq.Robot.from_example("ur5")
    q_init = np.array([0.0, -1.2, 1.4, -1.77, -1.57, 0.0])
    cfg = tq.Configuration(robot, q_init)
    tool = tq.FrameTask(TOOL, position_cost=1.0, orientation_cost=0.5, gain=0.5, name="tool")
    tool.set_target_from_configuration(cfg)
    home = tool.target.copy()

    # The reach at full extension, from the shoulder joint, measured on the model.
    straight = q_init.copy()
    straight[robot.joint_id(ELBOW) - 1] = 0.0
    shoulder = cfg.data.oMi[robot.joint_id("shoulder_lift_joint")].translation.copy()
    cfg_straight = tq.Configuration(robot, straight)
    reach = np.linalg.norm(cfg_straight.get_transform_frame_to_world(TOOL).translation - shoulder)
    start = home.translation
    out = start - shoulder
    out[2] = 0.0
    out /= np.linalg.norm(out)
    # circle through the start point, in the plane (radial, z), far side at stretch * reach
    d0 = float(np.linalg.norm(start - shoulder))
    radius = 0.5 * max(stretch * reach - d0, 0.05)
    center = start + radius * out

    def update(t: float, c: tq.Configuration) -> None:
        w = 2.0 * np.pi / period
        a = np.pi + w * t  # starts at the start point, on the near side
        p = center + radius * (np.cos(a) * out + np.array([0.0, 0.0, np.sin(a)]))
        dp = radius * w * (-np.sin(a) * out + np.array([0.0, 0.0, np.cos(a)]))
        tool.set_target(home)
        track_point(tool, c, p, dp)

    def elbow_bend(c: tq.Configuration) -> float:
        return float(abs(c.q[robot.joint_id(ELBOW) - 1]))

    return tq.Scenario(
        name="ur5_circle",
        robot=robot,
        levels=[[tool], [tq.DampingTask(cost=1e-2)]],
        level_names=["tool pose", "damping"],
        q_init=q_init,
        dt=dt,
        steps=steps,
        limits=hard_limits(),
        update=update,
        methods=("lexicographic", "weighted", "nullspace"),
        metrics=[tq.Metric("elbow bend (0 = singular)", "rad", elbow_bend, worst="min")],
        # damping: the closed form's damped inverse and the weighted QP's regulariser
        options={"eps": 1e-3, "damping": 0.05},
        description=(
            f"UR5 tool on a {2 * radius * 100:.0f} cm circle whose far side is at the edge of "
            "reach (elbow singularity); no null space"
        ),
    )
