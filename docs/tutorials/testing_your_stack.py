"""Comparing the QP formulations with the closed form in your own tests.

``taskqp.testing`` computes closed-form references independently of the QP
code path (the strict recursion for ``lexicographic``, weighted least squares
for ``weighted``) and solves the QPs with ``fast_path=False`` so the backends
really run. Put calls like these in your own pytest files.

Run it with ``python docs/tutorials/testing_your_stack.py``.
"""

import numpy as np

import taskqp as tq
from taskqp.testing import assert_closed_form_agrees

robot = tq.Robot.planar(n_links=5, link_length=0.4)
cfg = tq.Configuration(robot, np.array([0.3, 0.4, 0.3, 0.2, 0.1]))
dt = 0.01  # s

hand = tq.FrameTask("end_effector", position_cost=1.0, orientation_cost=0.0, gain=0.2)
goal = tq.Configuration(robot, np.array([0.5, 0.3, 0.4, 0.1, 0.2]))
hand.set_target(goal.get_transform_frame_to_world("end_effector"))
stack = tq.Stack([[hand], [tq.PostureTask(cost=0.1, gain=0.1)]])


def test_stack_matches_closed_form():
    """What a test in your suite looks like: raises AssertionError on a mismatch."""
    return assert_closed_form_agrees(
        stack, cfg, dt, methods=("lexicographic", "weighted"), solvers=("daqp", "proxqp", "osqp")
    )


# 1. Nothing active: every run must agree with its reference.
report = test_stack_matches_closed_form()
print(report)

# 2. A hard bound that binds: cap every joint at 0.5 rad/s (a hard inequality
#    held as a constraint). The QP now has to differ from the closed form.
v_free = tq.solve(stack, cfg, dt, method="nullspace")
cap = tq.LinearInequalityTask(np.eye(cfg.nv), -0.5, 0.5, name="speed_cap")
solver = tq.Solver(stack, method="lexicographic", solver="daqp", constraints=[cap])
v_capped = solver.solve(cfg, dt)
print(f"\nclosed form: max |v| = {np.max(np.abs(v_free)):.2f} rad/s (knows no bound)")
active = solver.last_result.active
print(f"capped QP:   max |v| = {np.max(np.abs(v_capped)):.4f} rad/s, active: {active}")

# 3. With a bound active, check what must still hold instead: the bound itself,
#    and that level 1 is as good as it can be under the bound. The best level-1
#    residual under the box comes from an independent bounded least-squares solver.
from scipy.optimize import lsq_linear  # noqa: E402

A1, b1 = hand.compute_rows(cfg, dt).A, hand.compute_rows(cfg, dt).b
keep = np.abs(hand.row_costs(6)) > 0  # orientation rows have cost 0: not part of the task
best = lsq_linear(A1[keep], b1[keep], bounds=(-0.5, 0.5), tol=1e-12).x
residual_qp = float(np.linalg.norm(A1[keep] @ v_capped - b1[keep]))
residual_best = float(np.linalg.norm(A1[keep] @ best - b1[keep]))
print(f"level-1 residual: QP {residual_qp:.6f}, best possible under the cap {residual_best:.6f}")
