"""Obstacles: the Panda's hand is sent into a ball; collision avoidance holds it off.

The target is the centre of the ball, 20 cm in front of the hand.

The same reach runs three times:

1. without collision avoidance: the hand goes straight through the ball;
2. with ``CollisionAvoidanceTask`` as a hard constraint: no pair of shapes
   (the ball, the table, the robot's own links) comes closer than 2 cm;
   the hand stops in front of the ball;
3. with the collision task as a priority level *below* the hand: the hand
   task comes first, so the hand reaches its target through the ball, and
   collision is only minimised with the freedom left.

Halfway, the ball is moved out of the way with ``set_center``: the hand then
completes its reach in run 2 as well.

Run it with ``python docs/tutorials/obstacles.py``.
"""

import numpy as np
import pinocchio as pin

import taskqp as tq

robot = tq.Robot.from_example("panda")  # fingers locked
dt = 0.01  # s
HAND = "panda_hand_tcp"

start = tq.Configuration(robot).get_transform_frame_to_world(HAND)
centre = start.translation + np.array([0.2, 0.0, 0.0])  # the ball's centre (m)
target = pin.SE3(start.rotation, centre)  # the hand is sent into the middle of the ball


def reach(mode: str, steps: int = 200) -> dict:
    """Run the reach; return the smallest distance over the run and the final hand error (m)."""
    cfg = tq.Configuration(robot)
    # A ball (radius 6 cm) around the target, and the table top at z = 0.
    ball = tq.Sphere(centre, 0.06, name="ball")
    table = tq.HalfSpace(normal=[0.0, 0.0, 1.0], offset=0.0, name="table")
    avoid = tq.CollisionAvoidanceTask(
        obstacles=[ball, table],
        self_collision=True,
        safety_distance=0.02,  # dₛ, m
        influence_distance=0.08,  # dᵢ, m: farther pairs give no row
        gain=3.0,  # ξ, m/s: at most (dᵢ − dₛ)/dt = 6 m/s
    )
    hand = tq.FrameTask(HAND, target, position_cost=1.0, orientation_cost=0.1, gain=0.3)
    posture = tq.PostureTask(cost=0.01, gain=0.1)
    limits = [tq.ConfigurationLimit(), tq.VelocityLimit()]
    if mode == "off":
        solver = tq.Solver(tq.Stack([[hand], [posture]]), limits=limits)
    elif mode == "constraint":
        solver = tq.Solver(tq.Stack([[hand], [posture]]), limits=limits, constraints=[avoid])
    else:  # "below": an inequality level under the hand
        solver = tq.Solver(tq.Stack([[hand], [avoid], [posture]]), limits=limits)
    closest, error_at_half = np.inf, None
    for k in range(steps):
        if k == steps // 2:
            error_at_half = np.linalg.norm(
                cfg.get_transform_frame_to_world(HAND).translation - target.translation
            )
            ball.set_center(centre + np.array([0.0, 0.3, 0.0]))  # out of the way
        cfg.integrate_inplace(solver.solve(cfg, dt), dt)
        closest = min(closest, avoid.min_distance(cfg))
    error = np.linalg.norm(cfg.get_transform_frame_to_world(HAND).translation - target.translation)
    return {"closest": closest, "error_at_half": error_at_half, "error": error}


runs = {mode: reach(mode) for mode in ("off", "constraint", "below")}
print(f"{'collision':12s} {'closest (mm)':>13s} {'error at 1 s (mm)':>18s} {'final (mm)':>11s}")
for mode, r in runs.items():
    print(
        f"{mode:12s} {r['closest'] * 1e3:13.1f} {r['error_at_half'] * 1e3:18.1f} "
        f"{r['error'] * 1e3:11.3f}"
    )
