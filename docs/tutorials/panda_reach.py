"""Panda reach with joint limits: the closed form overshoots, the QP does not.

The hand must move 10 cm along its own x axis and turn 150° about its own z
axis. Done by the wrist alone, that turn needs joint 7 past its upper limit
(2.90 rad). The closed-form law does not know the limits and goes past it;
the lexicographic QP holds joint 7 at its limit and still realises the pose
through the other joints; the weighted QP respects the limits too but lets
the posture task pull the hand slightly off (its priorities are soft).

Run it with ``python docs/tutorials/panda_reach.py``.
"""

import numpy as np
import pinocchio as pin

import taskqp as tq

robot = tq.Robot.from_example("panda")  # fingers locked: 7 joints
q_min = robot.model.lowerPositionLimit  # rad
q_max = robot.model.upperPositionLimit  # rad
v_max = robot.model.velocityLimit  # rad/s
dt = 0.01  # s


def reach(method: str, steps: int = 150) -> dict:
    """Run the reach with one method; return the worst limit excursions and the final error."""
    cfg = tq.Configuration(robot)  # SRDF "default" posture
    hand = tq.FrameTask("panda_hand", position_cost=1.0, orientation_cost=1.0, gain=0.2)
    # The target, expressed from the current hand pose: a motion in the hand's own axes.
    turn = pin.SE3(pin.utils.rpyToMatrix(0.0, 0.0, np.deg2rad(150.0)), np.array([0.1, 0.0, 0.0]))
    hand.set_target(cfg.get_transform_frame_to_world("panda_hand") * turn)
    stack = tq.Stack([[hand], [tq.PostureTask(cost=0.1, gain=0.1)]])
    if method == "nullspace":
        solver = tq.Solver(stack, method="nullspace")  # the closed form takes no limits
    else:
        limits = [tq.ConfigurationLimit(gain=0.5), tq.VelocityLimit()]
        solver = tq.Solver(stack, method=method, solver="daqp", limits=limits)
    position_excess = velocity_ratio = 0.0
    for _ in range(steps):
        v = solver.solve(cfg, dt)
        velocity_ratio = max(velocity_ratio, float(np.max(np.abs(v) / v_max)))
        cfg.integrate_inplace(v, dt)
        q = cfg.q
        position_excess = max(position_excess, float(np.max(q - q_max)), float(np.max(q_min - q)))
    return {
        "position_excess": position_excess,  # rad past a limit (0 if none)
        "velocity_ratio": velocity_ratio,  # max |v| / v_max
        "pose_error": float(np.linalg.norm(hand.compute_error(cfg))),  # m and rad
        "q7": float(cfg.q[6]),
    }


results = {method: reach(method) for method in ("nullspace", "lexicographic", "weighted")}
print(f"{'method':14s} {'past a limit':>13s} {'max |v|/v_max':>14s} {'pose error':>11s} {'q7':>7s}")
for method, r in results.items():
    print(
        f"{method:14s} {r['position_excess']:10.3f} rad {r['velocity_ratio']:14.2f} "
        f"{r['pose_error']:11.1e} {r['q7']:7.3f}"
    )
print(f"joint 7 upper limit: {q_max[6]:.3f} rad")
