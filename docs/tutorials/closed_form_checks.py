"""The textbook closed-form formulas, checked numerically in taskqp.

Three observations:

1. A pseudoinverse written as ``Vt.T @ diag(1/S) @ U.T`` after NumPy's default
   (full) SVD only fits together for a square J; on a 6x3 Jacobian it raises.
2. A 6x3 Jacobian has more rows than joints: there is no null space at all,
   so ``I − J⁺J = 0`` and secondary objectives have no effect. Redundancy
   needs more joints than task rows, e.g. 3x7.
3. On a redundant 3x7 J, the two-level stack "task, then weighted gradients"
   gives exactly Liégeois' gradient-projection law with a weighted sum of
   costs, by the closed form and by the lexicographic QP.

Run it with ``python docs/tutorials/closed_form_checks.py``.
"""

import numpy as np

import taskqp as tq

rng = np.random.default_rng(7)
J_tall = rng.standard_normal((6, 3))
x_dot = np.array([0.05, 0.0, 0.0, 0.0, 0.0, 0.0])  # task velocity

# 1. The full SVD: U is 6x6, Vt 3x3, S has 3 entries.
U, S, Vt = np.linalg.svd(J_tall)
try:
    Vt.T @ np.diag(1.0 / S) @ U.T
    full_svd_failed = False
except ValueError:
    full_svd_failed = True
J_pinv = tq.truncated_pinv(J_tall, eps=1e-4)  # thin SVD: any shape
print(f"full-SVD formula on a 6x3 J raises: {full_svd_failed}; thin SVD gives {J_pinv.shape}")

# 2. No redundancy in a 6x3 task.
N_tall = tq.nullspace_projector(J_tall)
print(f"6x3: max |I - J+J| = {np.max(np.abs(N_tall)):.1e} (nothing left for secondary goals)")

# 3. A redundant 3x7 task with joint-limit and posture gradients below it.
J = rng.standard_normal((3, 7))
x_dot = np.array([0.05, -0.02, 0.01])
q = np.array([0.8, -1.0, 0.5, 0.2, -0.3, 1.1, 0.0])  # rad, a plain joint vector
q_min, q_max = np.full(7, -1.5), np.full(7, 1.5)
q_ref = np.zeros(7)
alpha, w_limits, w_posture = 0.2, 1.0, 0.3

task = tq.LinearTask(J, x_dot)
secondary = tq.GradientTask(
    [(w_limits, tq.JointLimitCost(q_min, q_max)), (w_posture, tq.PostureCost(q_ref))],
    alpha=alpha,
)
stack = tq.Stack([[task], [secondary]])
dt = 0.01  # s (not used by these rows)
v_closed = tq.solve(stack, q, dt, method="nullspace")
v_qp = tq.solve(stack, q, dt, method="lexicographic")

# The gradient-projection law, written out with NumPy only.
grad = w_limits * 2.0 * (q - (q_min + q_max) / 2) / (q_max - q_min) ** 2 + w_posture * (q - q_ref)
Jp = np.linalg.pinv(J)
v_formula = Jp @ x_dot - alpha * (np.eye(7) - Jp @ J) @ grad

closed_vs_formula = float(np.max(np.abs(v_closed - v_formula)))
qp_vs_formula = float(np.max(np.abs(v_qp - v_formula)))
print(f"3x7: max |v_nullspace - the law| = {closed_vs_formula:.1e}")
print(f"3x7: max |v_lexicographic - the law| = {qp_vs_formula:.1e}")
print(f"task still exact: max |J v - x_dot| = {np.max(np.abs(J @ v_closed - x_dot)):.1e}")
