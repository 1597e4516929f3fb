"""Talos whole-body hierarchy: feet fixed, balance, reach, posture.

A 38-DoF humanoid on a floating base (the first 6 velocity entries are the
pelvis twist in its own axes). The feet are *hard constraints*: they must not
move at all. Below them, in strict priority: keep the centre of mass where
it is, move the left gripper 15 cm forward and 10 cm up, and stay near the
half-sitting posture with whatever freedom is left.

Run it with ``python docs/tutorials/talos_whole_body.py``.
"""

import numpy as np

import taskqp as tq

robot = tq.Robot.from_example("talos")  # URDF + SRDF of example-robot-data, offline
cfg = tq.Configuration(robot)  # the SRDF's half-sitting posture
dt = 0.01  # s

feet = []
for sole in ("left_sole_link", "right_sole_link"):
    foot = tq.FrameTask(sole, position_cost=1.0, orientation_cost=1.0)
    foot.set_target_from_configuration(cfg)
    feet.append(foot)

com = tq.ComTask(cost=1.0, gain=0.5)
com.set_target_from_configuration(cfg)  # hold the CoM over the feet (m, world frame)

hand = tq.FrameTask("gripper_left_base_link", position_cost=1.0, orientation_cost=0.0, gain=0.2)
start = cfg.get_transform_frame_to_world("gripper_left_base_link")
target = start.copy()
target.translation = start.translation + np.array([0.15, 0.0, 0.10])  # m, world frame
hand.set_target(target)

posture = tq.PostureTask(cost=0.05, gain=0.1)  # joints only: the free-flyer rows are left out

stack = tq.Stack([[com], [hand], [posture]], names=["balance", "reach", "posture"])
solver = tq.Solver(stack, method="lexicographic", solver="daqp", constraints=feet)

foot_poses = [cfg.get_transform_frame_to_world(f.frame) for f in feet]
for _ in range(40):
    cfg.integrate_inplace(solver.solve(cfg, dt), dt)


def moved(frame: str, pose) -> float:
    """Distance (m) a frame's origin moved from ``pose``."""
    return float(
        np.linalg.norm(cfg.get_transform_frame_to_world(frame).translation - pose.translation)
    )


foot_drift = max(moved(f.frame, p) for f, p in zip(feet, foot_poses, strict=True))
com_drift = float(np.linalg.norm(cfg.get_com_in_world() - com.target))
hand_error = moved("gripper_left_base_link", target)
print(f"feet drift: {foot_drift:.2e} m (hard constraints)")
print(f"CoM drift:  {com_drift:.2e} m (level 1)")
reach = float(np.linalg.norm(target.translation - start.translation))
print(f"hand error: {reach:.3f} m -> {hand_error:.1e} m (level 2)")
for report in solver.last_result.levels:
    print(f"  {report.label}: residual {report.residual:.2e}, freedom left {report.freedom}")
