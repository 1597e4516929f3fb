"""A first stack: a planar arm reaches a point while staying comfortable.

Level 1 moves the end effector to a target 0.44 m away; level 2 descends a
weighted sum of two costs (joint-limit avoidance and a preferred posture)
in whatever freedom level 1 leaves. The closed-form law solves it.

Run it with ``python docs/tutorials/first_stack.py``.
"""

import numpy as np

import taskqp as tq

# A 4-link planar chain built in code: joints rotate about z, links lie along x.
robot = tq.Robot.planar(n_links=4, link_length=0.5)
cfg = tq.Configuration(robot, np.array([0.4, 0.3, 0.2, 0.1]))

# Level 1: the end effector's position (orientation left free: cost 0).
hand = tq.FrameTask("end_effector", position_cost=1.0, orientation_cost=0.0, gain=0.5)
target = cfg.get_transform_frame_to_world("end_effector")  # pin.SE3, world frame
target.translation = np.array([1.0, 1.2, 0.0])  # m, within the 2 m reach
hand.set_target(target)


def distance_to_target() -> float:
    """World-frame distance from the end effector to the target (m)."""
    tip = cfg.get_transform_frame_to_world("end_effector").translation
    return float(np.linalg.norm(tip - target.translation))


# Level 2: v ≈ −α (1.0 ∇H_joint_limits + 0.3 ∇H_posture), the posture
# preferring a raised shoulder. α is in rad/s per unit of gradient.
shoulder_up = np.array([1.2, 0.0, 0.0, 0.0])  # rad
comfort = tq.GradientTask(
    [(1.0, tq.JointLimitCost()), (0.3, tq.PostureCost(q_ref=shoulder_up))],
    alpha=2.0,
)
stack = tq.Stack([[hand], [comfort]])

dt = 0.01  # s
initial_error = distance_to_target()
for _ in range(100):
    v = tq.solve(stack, cfg, dt, method="nullspace")  # rad/s, one per joint
    cfg.integrate_inplace(v, dt)

final_error = distance_to_target()
final_q = cfg.q


def comfort_value(configuration: tq.Configuration) -> float:
    """The combined secondary cost 1.0 H_joint_limits + 0.3 H_posture."""
    return sum(w * cost.value(configuration) for w, cost in comfort.terms)


# The same reach without level 2: the arm gets there too, less comfortably.
alone = tq.Configuration(robot, np.array([0.4, 0.3, 0.2, 0.1]))
for _ in range(100):
    alone.integrate_inplace(tq.solve(tq.Stack([[hand]]), alone, dt, method="nullspace"), dt)

with_comfort, without_comfort = comfort_value(cfg), comfort_value(alone)
print(f"position error: {initial_error:.3f} m -> {final_error:.2e} m after 100 steps")
print("final q (rad):", np.round(final_q, 3))
print(f"secondary cost: {with_comfort:.4f} with level 2, {without_comfort:.4f} without")
