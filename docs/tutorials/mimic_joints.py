"""Mimic joints: the Panda's gripper (Pinocchio's mimic joints) and Alex's hands (couplings)."""

from pathlib import Path

import numpy as np
import pinocchio as pin

import taskqp as tq
from taskqp.robot import example_robot_data_dir

DT = 0.01  # s
LIMITS = [tq.ConfigurationLimit(gain=0.5), tq.VelocityLimit()]


def joint_q(robot: tq.Robot, q: np.ndarray, name: str) -> float:
    """The q entry of a one-DoF joint (rad or m)."""
    return float(q[robot.model.joints[robot.joint_id(name)].idx_q])


# --- The Panda: finger 2 mimics finger 1, read by Pinocchio -----------------------------
panda = tq.Robot.from_example("panda_with_fingers", mimic=True)
print(f"{panda}: {panda.mimic_note}")

cfg = tq.Configuration(panda)
hold = tq.FrameTask("panda_hand")  # the hand stays put: only the fingers can move
hold.set_target_from_configuration(cfg)
pose = cfg.get_transform_frame_to_world("panda_rightfinger")
wide_open = pin.SE3(pose.rotation, pose.translation - 0.1 * pose.rotation[:, 1])
finger = tq.FrameTask("panda_rightfinger", wide_open, position_cost=1.0, orientation_cost=0.0)
solver = tq.Solver([[finger]], constraints=[hold], limits=LIMITS)
for _ in range(100):
    cfg.integrate_inplace(solver.solve(cfg, DT), DT)
opening = joint_q(panda, cfg.q, "panda_finger_joint1")
left = cfg.get_transform_frame_to_world("panda_leftfinger").translation
right = cfg.get_transform_frame_to_world("panda_rightfinger").translation
gap = float(np.linalg.norm(left - right))
print(f"finger joint 1: {opening:.4f} m (limit 0.04); the fingers {gap:.4f} m apart")

# --- Alex: Pinocchio refuses its tags, so hard couplings hold them ----------------------
path = Path(example_robot_data_dir()) / "alex_description/urdf/alex_psyonic_hands.urdf"
alex = tq.Robot.from_urdf(path, mimic=True)
print(f"{alex}: {len(alex.couplings)} couplings")
index = next(m for m in alex.couplings if m.joint == "Left_index_q2")
i1 = alex.model.joints[alex.joint_id(index.primary)].idx_q
upper = float(alex.model.upperPositionLimit[i1])
print(f"{index.joint} = {index.multiplier:.4f} {index.primary} + {index.offset:.4f} rad")
print(f"{index.primary} upper limit: {upper:.4f} rad (the URDF's 2.0944, capped by q2's 2.6586)")

start = alex.q0.copy()  # the neutral posture, each mimicking joint put on its coupling
start[i1] = upper - 0.5  # the index half a radian below its limit
cfg = tq.Configuration(alex, alex.couple(start))
hold = tq.FrameTask("LeftGripperYawLink")  # the palm: only the fingers move
hold.set_target_from_configuration(cfg)
curled = start.copy()
curled[i1] = upper + 0.05  # a fingertip pose just past what the limits allow
tip_target = tq.Configuration(alex, alex.couple(curled)).get_transform_frame_to_world(
    "Left_index_anchor"
)
tip = tq.FrameTask("Left_index_anchor", tip_target)  # a pose the fingertip passes through
solver = tq.Solver([[tip], [tq.PostureTask(cost=1e-4)]], constraints=[hold], limits=LIMITS)
drift = 0.0
for _ in range(200):
    cfg.integrate_inplace(solver.solve(cfg, DT), DT)
    q = cfg.q
    off = [
        joint_q(alex, q, m.joint) - m.follow(joint_q(alex, q, m.primary)) for m in alex.couplings
    ]
    drift = max(drift, float(np.abs(off).max()))
q1 = joint_q(alex, cfg.q, index.primary)
q2 = joint_q(alex, cfg.q, index.joint)
print(f"index: q1 = {q1:.4f}, q2 = {q2:.4f} rad; couplings held to {drift:.1e} rad")

# --- Both paths, one answer: Pinocchio's mimic joints vs the couplings ------------------
coupled = tq.Robot.from_example("panda_with_fingers", mimic="coupling")
q = panda.q0.copy()
q[7] = 0.02
velocities = []
for robot, q_robot in ((panda, q), (coupled, np.append(q, q[7]))):
    c = tq.Configuration(robot, q_robot)
    tasks = []
    for frame in ("panda_rightfinger", "panda_leftfinger", "panda_link4"):
        task = tq.FrameTask(frame, position_cost=1.0, orientation_cost=0.3)
        task.set_target(
            c.get_transform_frame_to_world(frame) * pin.exp6(pin.Motion(np.full(6, 0.02)))
        )
        tasks.append(task)
    velocities.append(tq.solve([tasks[:1], tasks[1:]], c, DT, limits=LIMITS))
v_mimic, v_coupled = velocities  # nv 8 and 9: finger 2's velocity is finger 1's
same = float(np.abs(v_coupled - np.append(v_mimic, v_mimic[7])).max())
print(f"Pinocchio mimic joints vs couplings: the velocities agree to {same:.1e}")
