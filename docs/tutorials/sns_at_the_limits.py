"""A planar arm at its joint limits: closed form, Saturation in the Null Space, lexicographic QP.

A four-link arm folds its tip towards a point close to its base. The joints
may not bend past ±1.2 rad, nor turn faster than 1.5 rad/s. The closed form
(``method="nullspace"``) does not know the limits and bends past them; SNS
(``method="sns"``) holds each joint that would overshoot at its bound,
removes it from the level's null space and solves again, and scales the tip's
step when no such set of joints can do it whole; the lexicographic QP solves
one QP per level within the same box.

Run it with ``python docs/tutorials/sns_at_the_limits.py``.
"""

import time

import numpy as np

import taskqp as tq

robot = tq.Robot.planar(n_links=4, link_length=0.3, q_min=-1.2, q_max=1.2, v_max=1.5)
q_start = np.array([0.1, 0.4, 0.5, 0.4])  # rad
target = np.array([0.22, 0.42, 0.0])  # m, in the plane of the arm
dt = 0.01  # s
steps = 120


def run(method: str) -> dict:
    """Run the reach with one method; return its trajectories and figures."""
    cfg = tq.Configuration(robot, q_start)
    tip = tq.FrameTask("end_effector", position_cost=[1.0, 1.0, 0.0], orientation_cost=0.0)
    tip.gain = 0.5
    start = cfg.get_transform_frame_to_world("end_effector")
    tip.set_target(type(start)(start.rotation, target))
    posture = tq.PostureTask(cost=0.1, gain=0.2)
    posture.set_target(q_start)
    stack = tq.Stack([[tip], [posture]])
    limits = [tq.ConfigurationLimit(gain=0.5), tq.VelocityLimit()]
    if method == "nullspace":
        solver = tq.Solver(stack, method="nullspace")  # the closed form takes no limits
    else:
        solver = tq.Solver(stack, method=method, limits=limits)
    qs, tips, scales, saturated, times = [cfg.q], [start.translation], [], [], []
    for _ in range(steps):
        t0 = time.perf_counter()
        v = solver.solve(cfg, dt)
        times.append(time.perf_counter() - t0)
        if method == "sns":
            level = solver.last_result.levels[0]
            scales.append(level.scale)
            saturated.append(list(level.saturated))
        cfg.integrate_inplace(v, dt)
        qs.append(cfg.q)
        tips.append(cfg.get_transform_frame_to_world("end_effector").translation)
    q = np.array(qs)
    return {
        "q": q,  # rad, (steps + 1) x 4
        "tip": np.array(tips),  # m
        "past_limit": float(max(np.max(np.abs(q)) - 1.2, 0.0)),  # rad
        "tip_error": float(np.linalg.norm(tips[-1][:2] - target[:2])),  # m
        "scales": scales,
        "saturated": saturated,
        "step_time": float(np.median(times)),  # s
    }


results = {method: run(method) for method in ("nullspace", "sns", "lexicographic")}
print(f"{'method':14s} {'past a limit':>13s} {'tip error':>10s}")
for method, r in results.items():
    print(f"{method:14s} {r['past_limit']:9.3f} rad {r['tip_error'] * 1e3:7.2f} mm")

sns = results["sns"]
first = next(k for k, names in enumerate(sns["saturated"]) if names)
print(f"sns: step {first} first saturates {', '.join(sns['saturated'][first])}")
print(f"sns: smallest scale of the tip's level {min(sns['scales']):.2f}")

# One step at the limits, checked against the references (taskqp.testing).
cfg = tq.Configuration(robot, results["sns"]["q"][first])
tip = tq.FrameTask("end_effector", position_cost=[1.0, 1.0, 0.0], orientation_cost=0.0, gain=0.5)
start = cfg.get_transform_frame_to_world("end_effector")
tip.set_target(type(start)(start.rotation, target))
check = tq.testing.assert_sns_consistent(
    tq.Stack([[tip]]), cfg, dt, limits=[tq.ConfigurationLimit(), tq.VelocityLimit()]
)
print(check)
