"""A humanoid from your own URDF: feet held as hard constraints, then balance, crouch, reach.

The robot is loaded from a URDF file by its path, as you would load your own
robot; Unitree's G1 (29 joints), shipped with example-robot-data, stands in
for it here. ``floating_base=True`` adds the free-flyer that a walking robot
needs (nq = 7 + 29, nv = 6 + 29). The feet are hard constraints: they do not
move at all. Below them, in strict priority: keep the centre of mass over the
middle of the feet (horizontally), lower the pelvis by 4 cm, bring the right
hand 12 cm forward, and stay near the starting posture with what is left. The
joints' position and velocity limits from the URDF are hard limits.

Run it with ``python docs/tutorials/humanoid_from_urdf.py``.
"""

from pathlib import Path

import numpy as np

import taskqp as tq
from taskqp.robot import example_robot_data_dir

# Your own file would go here, e.g. urdf = Path("~/robots/my_humanoid.urdf").expanduser()
urdf: Path = example_robot_data_dir() / "g1_description" / "urdf" / "g1_29dof_rev_1_0.urdf"
robot = tq.Robot.from_urdf(
    urdf,
    floating_base=True,
    # where the URDF's package:// URIs resolve (its meshes; taskqp needs only the kinematics)
    package_dirs=[str(urdf.parents[2])],
)
print(f"{robot.name}: nq = {robot.nq}, nv = {robot.nv}")

# Without an SRDF the reference posture is the neutral one: legs straight, knees
# almost on their limit. Start from slightly bent knees instead, joint by joint.
q_start = robot.q0.copy()
for side in ("left", "right"):
    for joint, angle in (("hip_pitch", -0.3), ("knee", 0.6), ("ankle_pitch", -0.3)):  # rad
        joint_id = robot.model.getJointId(f"{side}_{joint}_joint")
        q_start[robot.model.idx_qs[joint_id]] = angle
cfg = tq.Configuration(robot, q_start)
dt = 0.01  # s

feet = []
for link in ("left_ankle_roll_link", "right_ankle_roll_link"):
    foot = tq.FrameTask(link, position_cost=1.0, orientation_cost=1.0)
    foot.set_target_from_configuration(cfg)
    feet.append(foot)

# The CoM over the middle of the feet, horizontally (height free: cost 0 on z).
feet_middle = 0.5 * sum(cfg.get_transform_frame_to_world(f.frame).translation for f in feet)
com_target = cfg.get_com_in_world().copy()
com_target[:2] = feet_middle[:2]
balance = tq.ComTask(target=com_target, cost=[1.0, 1.0, 0.0], gain=0.5)

pelvis = tq.FrameTask("pelvis", position_cost=1.0, orientation_cost=1.0, gain=0.3)
pelvis_start = cfg.get_transform_frame_to_world("pelvis")
pelvis_target = pelvis_start.copy()
pelvis_target.translation[2] -= 0.04  # m: crouch, pelvis kept upright
pelvis.set_target(pelvis_target)

hand = tq.FrameTask("right_rubber_hand", position_cost=1.0, orientation_cost=0.0, gain=0.3)
hand_start = cfg.get_transform_frame_to_world("right_rubber_hand")
hand_target = hand_start.copy()
hand_target.translation += np.array([0.12, 0.0, 0.0])  # m, world frame
hand.set_target(hand_target)

posture = tq.PostureTask(target=q_start, cost=0.05, gain=0.1)

solver = tq.Solver(
    tq.Stack(
        [[balance], [pelvis], [hand], [posture]], names=["balance", "crouch", "reach", "rest"]
    ),
    method="lexicographic",
    constraints=feet,
    limits=[tq.ConfigurationLimit(gain=0.5), tq.VelocityLimit()],
)

foot_poses = [cfg.get_transform_frame_to_world(f.frame) for f in feet]
for _ in range(150):
    cfg.integrate_inplace(solver.solve(cfg, dt), dt)

foot_drift = max(
    float(np.linalg.norm(cfg.get_transform_frame_to_world(f.frame).translation - p.translation))
    for f, p in zip(feet, foot_poses, strict=True)
)
com_error = float(np.linalg.norm((cfg.get_com_in_world() - com_target)[:2]))
pelvis_now = cfg.get_transform_frame_to_world("pelvis").translation
pelvis_drop = float(pelvis_start.translation[2] - pelvis_now[2])
hand_now = cfg.get_transform_frame_to_world("right_rubber_hand").translation
hand_error = float(np.linalg.norm(hand_now - hand_target.translation))
q_min, q_max = robot.model.lowerPositionLimit[7:], robot.model.upperPositionLimit[7:]
limit_excess = float(np.max(np.maximum(q_min - cfg.q[7:], cfg.q[7:] - q_max)))
print(f"feet drift:        {foot_drift:.1e} m (hard constraints)")
print(f"CoM off the feet:  {com_error:.1e} m (level 1, horizontal)")
print(f"pelvis lowered by: {pelvis_drop:.3f} m of 0.04 (level 2)")
print(f"hand error:        0.12 m -> {hand_error:.1e} m (level 3)")
print(f"joint limits:      {'held' if limit_excess <= 1e-9 else 'broken'}")
