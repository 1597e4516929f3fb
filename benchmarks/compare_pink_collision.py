"""Self-collision on the same scene: taskqp's velocity damper against Pink's SelfCollisionBarrier.

    python benchmarks/compare_pink_collision.py [--steps 400]

The Panda's hand is sent next to its own shoulder: reached without collision
avoidance, the hand comes within 3 mm of the upper arm (row "off"). Both
libraries get the same tasks (hand position and softly orientation, a
low-cost posture), the same joint position and velocity limits, the same
collision geometry (the URDF meshes' convex hulls with the SRDF's pairs) and
the same minimum distance ``d = 2 cm``; both solve one weighted QP per step
with DAQP (Pink's only formulation), and taskqp also as a strict hierarchy
with the collision task as a hard constraint. Reported: the smallest
self-collision distance over the run (measured the same way for both, by
coal on the hulls), the final hand error, and the median time of one
control step (solve only).

Pink's barrier is a control barrier function with a "safe displacement"
regulariser; its gain and the default ``safe_displacement_gain`` are kept.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pinocchio as pin

import taskqp as tq
from taskqp.collision_geometry import convex_collision_model

DT = 0.01
D_MIN = 0.02
HAND = "panda_hand_tcp"


def _scene() -> tuple[tq.Robot, pin.SE3]:
    robot = tq.Robot.from_example("panda")
    cfg = tq.Configuration(robot)
    home = cfg.get_transform_frame_to_world(HAND)
    # Close to the shoulder: reached without collision avoidance, the hand comes
    # within 3 mm of the upper arm.
    target = pin.SE3(home.rotation, np.array([0.05, 0.15, 0.3]))
    return robot, target


def run_taskqp(
    steps: int, method: str, robot: tq.Robot, target: pin.SE3, avoid_on: bool = True
) -> dict:
    cfg = tq.Configuration(robot)
    hand = tq.FrameTask(HAND, target, position_cost=1.0, orientation_cost=0.1, gain=0.3)
    posture = tq.PostureTask(cost=0.01, gain=0.1)
    avoid = tq.CollisionAvoidanceTask(
        self_collision=True, safety_distance=D_MIN, influence_distance=0.08, gain=3.0
    )
    levels = [[hand], [posture]] if method == "lexicographic" else [[hand, posture]]
    solver = tq.Solver(
        tq.Stack(levels),
        method=method,
        solver="daqp",
        limits=[tq.ConfigurationLimit(), tq.VelocityLimit()],
        constraints=[avoid] if avoid_on else [],
    )
    return _loop(steps, cfg, avoid, lambda: solver.solve(cfg, DT), hand, target)


def run_pink(steps: int, robot: tq.Robot, target: pin.SE3) -> dict:
    import pink
    from pink.barriers import SelfCollisionBarrier
    from pink.tasks import FrameTask, PostureTask

    geom = convex_collision_model(robot.collision_model)
    configuration = pink.Configuration(
        robot.model,
        robot.model.createData(),
        robot.q0,
        collision_model=geom,
        collision_data=pin.GeometryData(geom),
    )
    hand = FrameTask(HAND, position_cost=1.0, orientation_cost=0.1, gain=0.3)
    hand.set_target(target)
    posture = PostureTask(cost=0.01, gain=0.1)
    posture.set_target(robot.q0)
    barrier = SelfCollisionBarrier(n_collision_pairs=len(geom.collisionPairs), d_min=D_MIN)
    measure = tq.CollisionAvoidanceTask(self_collision=True)
    cfg = tq.Configuration(robot)

    def step() -> np.ndarray:
        return pink.solve_ik(
            configuration, [hand, posture], DT, solver="daqp", barriers=[barrier], damping=1e-12
        )

    def integrate(v: np.ndarray) -> None:
        configuration.integrate_inplace(v, DT)
        cfg.update(configuration.q)

    return _loop(steps, cfg, measure, step, None, target, integrate)


def _loop(steps, cfg, measure, solve, hand, target, integrate=None) -> dict:
    times, closest = [], np.inf
    for _ in range(steps):
        t0 = time.perf_counter()
        v = solve()
        times.append(time.perf_counter() - t0)
        if integrate is None:
            cfg.integrate_inplace(v, DT)
        else:
            integrate(v)
        closest = min(closest, measure.min_distance(cfg))
    error = np.linalg.norm(cfg.get_transform_frame_to_world(HAND).translation - target.translation)
    return {"closest": closest, "error": error, "step_us": float(np.median(times[10:]) * 1e6)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=400)
    args = parser.parse_args()
    robot, target = _scene()
    rows = [
        ("off (taskqp weighted)", run_taskqp(args.steps, "weighted", robot, target, False)),
        ("taskqp weighted", run_taskqp(args.steps, "weighted", robot, target)),
        ("taskqp lexicographic", run_taskqp(args.steps, "lexicographic", robot, target)),
    ]
    try:
        rows.append(("Pink SelfCollisionBarrier", run_pink(args.steps, robot, target)))
    except ImportError as exc:
        print(f"Pink not installed ({exc}); only taskqp runs")
    print(f"{'':28s} {'closest (mm)':>12s} {'hand error (mm)':>16s} {'step (µs)':>10s}")
    for label, r in rows:
        print(
            f"{label:28s} {r['closest'] * 1e3:12.1f} {r['error'] * 1e3:16.1f} {r['step_us']:10.0f}"
        )
    print(f"minimum distance asked: {D_MIN * 1e3:.0f} mm")


if __name__ == "__main__":
    main()
