"""The task of the "Add a task" guide: hold the heading of a planar arm's link.

On a planar arm every joint turns about the same axis, so the heading of a
link (rad) is the sum of the angles of the joints before it. The task asks for
that sum: one row, error ``e = Σ q_i − heading``, Jacobian a row of ones on
those joints' velocity entries.

Run it with ``python docs/guides/add_a_task.py``.
"""

import numpy as np

import taskqp as tq
from taskqp.exceptions import TaskDefinitionError


class HeadingTask(tq.Task):
    """Hold the sum of some revolute joints' angles at ``heading`` (rad)."""

    def __init__(self, joints, heading, cost=1.0, gain=1.0):
        super().__init__(cost=cost, gain=gain, name="heading")
        self.joints = list(joints)
        self.heading = float(heading)

    def compute_error_and_jacobian(self, configuration):
        model, q = configuration.model, configuration.q
        jacobian = np.zeros((1, configuration.nv))  # 1 x nv, in the tangent space
        angle = 0.0
        for name in self.joints:
            joint = model.joints[model.getJointId(name)]
            angle += q[joint.idx_q]  # rad
            jacobian[0, joint.idx_v] = 1.0
        return np.array([angle - self.heading]), jacobian


robot = tq.Robot.planar(n_links=4, link_length=0.5)
cfg = tq.Configuration(robot, np.array([0.2, 0.9, 0.8, 0.6]))
heading = HeadingTask(["joint1", "joint2", "joint3", "joint4"], heading=np.pi / 2, gain=0.2)

# 1. The Jacobian against central finite differences of the error.
jacobian_error = tq.testing.jacobian_error(heading, cfg)
print(f"max |Jacobian - finite differences| = {jacobian_error:.1e}")

# 2. In a stack: the tip's position first, the heading second (the arm is bent:
# a stretched arm is near a singularity of the tip, which the heading would then move).
tip = tq.FrameTask("end_effector", position_cost=1.0, orientation_cost=0.0, gain=0.5)
tip.set_target_from_configuration(cfg)
stack = tq.Stack([[tip], [heading]])
tip_start = cfg.get_transform_frame_to_world("end_effector").translation.copy()
for _ in range(100):
    cfg.integrate_inplace(tq.solve(stack, cfg, 0.01), 0.01)
tip_drift = float(
    np.linalg.norm(cfg.get_transform_frame_to_world("end_effector").translation - tip_start)
)
heading_error = float(abs(heading.compute_error(cfg)[0]))
print(f"tip moved {tip_drift:.1e} m; heading error {heading_error:.1e} rad")

# 3. A misspelt method is caught when the class is defined, not at the first solve.
try:

    class Misspelt(tq.Task):
        def compute_error_and_jacobain(self, configuration):  # sic
            return np.zeros(1), np.zeros((1, configuration.nv))

    refused = ""
except TaskDefinitionError as exc:
    refused = str(exc)
print(refused)
