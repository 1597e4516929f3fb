"""Writing your own task and your own cost function.

A task subclasses :class:`taskqp.Task` and says two things at the current
configuration: its error ``e(q)`` and its Jacobian ``∂e/∂q`` in the tangent
space. A cost subclasses :class:`taskqp.Cost` and gives ``H(q)`` and its
gradient. Everything else (rows, gains, costs, priorities, QP) is inherited.

Here, on a Panda arm:

* ``HandHeightTask``: one row, the hand's height above the floor (world z).
* ``ElbowHeightCost``: ``H(q) = −z_elbow(q)``, so descending it lifts the elbow.

Both derivatives are checked against finite differences before use.

Run it with ``python docs/tutorials/custom_task_and_cost.py``.
"""

import numpy as np
import pinocchio as pin

import taskqp as tq


class HandHeightTask(tq.Task):
    """Bring a frame's origin to a height (m) in the world frame: one row."""

    def __init__(self, frame: str, height: float, cost: float = 1.0, gain: float = 1.0):
        super().__init__(cost=cost, gain=gain, name=f"height:{frame}")
        self.frame = frame
        self.height = float(height)

    def compute_error(self, configuration):
        z = configuration.get_transform_frame_to_world(self.frame).translation[2]
        return np.array([z - self.height])  # m

    def compute_jacobian(self, configuration):
        # The world-aligned Jacobian's third row maps v to the origin's z velocity.
        J = configuration.get_frame_jacobian(self.frame, pin.LOCAL_WORLD_ALIGNED)
        return J[2:3, :]  # 1 x nv


class ElbowHeightCost(tq.Cost):
    """``H(q) = −z`` of a frame's origin in the world (m): lower is higher up."""

    name = "elbow_height"

    def __init__(self, frame: str):
        self.frame = frame

    def value(self, configuration):
        return -float(configuration.get_transform_frame_to_world(self.frame).translation[2])

    def gradient(self, configuration):
        J = configuration.get_frame_jacobian(self.frame, pin.LOCAL_WORLD_ALIGNED)
        return -J[2, :].copy()  # nv


robot = tq.Robot.from_example("panda")
cfg = tq.Configuration(robot)  # the SRDF's "default" posture
dt = 0.01  # s

# 1. Check the derivatives against central finite differences.
hand_height = HandHeightTask("panda_hand", height=0.35, gain=0.5)
elbow = ElbowHeightCost("panda_link4")
gradient_error = np.max(np.abs(elbow.gradient(cfg) - elbow.finite_difference_gradient(cfg)))

delta = 1e-6
J = hand_height.compute_jacobian(cfg)
J_fd = np.zeros_like(J)
for i in range(cfg.nv):
    step = np.zeros(cfg.nv)
    step[i] = delta
    plus = tq.Configuration(robot, pin.integrate(robot.model, cfg.q, step))
    minus = tq.Configuration(robot, pin.integrate(robot.model, cfg.q, -step))
    J_fd[:, i] = (hand_height.compute_error(plus) - hand_height.compute_error(minus)) / (2 * delta)
jacobian_error = float(np.max(np.abs(J - J_fd)))
print(f"max |gradient - finite differences| = {gradient_error:.1e}")
print(f"max |Jacobian - finite differences| = {jacobian_error:.1e}")

# 2. Use them in a stack: the hand height first, then lift the elbow, then posture.
lift_elbow = tq.GradientTask([(1.0, elbow)], alpha=0.5)
stack = tq.Stack([[hand_height], [lift_elbow], [tq.PostureTask(cost=0.1, gain=0.1)]])
elbow_start = -elbow.value(cfg)
for _ in range(60):
    cfg.integrate_inplace(tq.solve(stack, cfg, dt, method="lexicographic"), dt)

hand_z = cfg.get_transform_frame_to_world("panda_hand").translation[2]
elbow_end = -elbow.value(cfg)
print(f"hand height: {hand_z:.4f} m (target 0.35 m)")
print(f"elbow height: {elbow_start:.4f} m -> {elbow_end:.4f} m")
