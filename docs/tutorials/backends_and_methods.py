"""Swapping methods and backends: one stack, every formulation, every QP solver.

Three things to see:

1. The successive-projection formula (``nullspace_successive``) misses a
   feasible second task that the strict recursion (``nullspace``) and the
   lexicographic QP both realise.
2. With nothing active, the lexicographic QP gives the closed-form velocity on
   every backend (to each solver's tolerance), and the weighted QP a
   different, soft compromise.
3. A :class:`taskqp.Solver` keeps its backend's workspace across steps.

Run it with ``python docs/tutorials/backends_and_methods.py``.
"""

import numpy as np

import taskqp as tq
from taskqp.backends import available_solvers

# --- 1. The smallest stack where the section-7 formula and the recursion differ.
# Two joints, no robot model: a plain q vector is a joint-space configuration.
first = tq.LinearTask(np.array([[1.0, 0.0]]), np.array([1.0]), name="first")
second = tq.LinearTask(np.array([[1.0, 1.0]]), np.array([0.0]), name="second")
coupled = tq.Stack([[first], [second]])
q = np.zeros(2)
dt = 0.01  # s (LinearTask rows do not depend on it)

second_task_velocity = {}
for method in ("nullspace", "nullspace_successive", "lexicographic"):
    v = tq.solve(coupled, q, dt, method=method)
    second_task_velocity[method] = float((second.A @ v)[0])
    print(
        f"{method:21s} v = {np.round(v, 6)}  J2 v = {second_task_velocity[method]:+.3f} (wants 0)"
    )

# --- 2. A planar reach with a posture level, on every method and backend.
robot = tq.Robot.planar(n_links=5, link_length=0.4)
cfg = tq.Configuration(robot, np.array([0.3, 0.4, 0.3, 0.2, 0.1]))
hand = tq.FrameTask("end_effector", position_cost=1.0, orientation_cost=0.0, gain=0.3)
hand.set_target(
    tq.Configuration(robot, np.array([0.6, 0.2, 0.5, 0.1, 0.2])).get_transform_frame_to_world(
        "end_effector"
    )
)
posture = tq.PostureTask(cost=0.1, gain=0.2)
stack = tq.Stack([[hand], [posture]])

reference = tq.solve(stack, cfg, dt, method="nullspace")  # closed form
print(f"\n{'method':14s} {'backend':18s} max |v - v_nullspace| (rad/s)")
differences = {}
for method in ("lexicographic", "weighted"):
    for name in available_solvers():
        # fast_path=False makes the backend solve every QP even though nothing is
        # active (by default the closed-form step is returned when it keeps every bound).
        v = tq.solve(stack, cfg, dt, method=method, solver=name, fast_path=False)
        differences[method, name] = float(np.max(np.abs(v - reference)))
        print(f"{method:14s} {name:18s} {differences[method, name]:.2e}")

# --- 3. A Solver reused across a short loop (its QP workspace is warm started).
solver = tq.Solver(stack, method="lexicographic", solver="proxqp")
for _ in range(20):
    cfg.integrate_inplace(solver.solve(cfg, dt), dt)
print("\nlevel reports after 20 steps:")
for report in solver.last_result.levels:
    print(f"  {report.label}: residual {report.residual:.2e}, freedom left {report.freedom}")
