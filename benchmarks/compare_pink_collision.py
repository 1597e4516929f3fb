"""Self-collision on the same scene: taskqp's velocity damper against Pink's SelfCollisionBarrier.

    python benchmarks/compare_pink_collision.py [--steps 400] [--talos]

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

``--talos`` adds the scene of ``tasks/talos_self_collision.py`` (hands sent across
each other, d = 10 mm, 887 pairs, dt = 5 ms): taskqp runs the scenario itself
(soles as hard constraints, a CoM box level); Pink gets the nearest equivalent
(soles and CoM as high-cost tasks: Pink has no inequality task) with its barrier
over all 887 pairs, and over the 60 closest.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pinocchio as pin

import taskqp as tq
from taskqp.collision.geometry import convex_collision_model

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


def run_pink_talos(steps: int, n_pairs: int) -> dict:
    import pink
    from pink.barriers import SelfCollisionBarrier
    from pink.tasks import ComTask, FrameTask, PostureTask

    robot = tq.Robot.from_example("talos")
    geom = convex_collision_model(robot.collision_model)
    configuration = pink.Configuration(
        robot.model,
        robot.model.createData(),
        robot.q0,
        collision_model=geom,
        collision_data=pin.GeometryData(geom),
    )
    cfg = tq.Configuration(robot)
    tasks = []
    for sole in ("left_sole_link", "right_sole_link"):
        task = FrameTask(sole, position_cost=10.0, orientation_cost=10.0)
        task.set_target(cfg.get_transform_frame_to_world(sole))
        tasks.append(task)
    com = ComTask(cost=10.0)
    com.set_target(cfg.get_com_in_world())
    tasks.append(com)
    torso_pose = cfg.get_transform_frame_to_world("torso_2_link")
    hands = []
    for frame, side in (("gripper_left_base_link", -1.0), ("gripper_right_base_link", 1.0)):
        hand = FrameTask(frame, position_cost=1.0, orientation_cost=0.0, gain=0.05)
        target = cfg.get_transform_frame_to_world(frame)
        target.translation = torso_pose.translation + np.array([0.35, side * 0.08, 0.0])
        hand.set_target(target)
        hands.append(hand)
    torso = FrameTask("torso_2_link", position_cost=0.0, orientation_cost=1.0, gain=0.5)
    torso.set_target(torso_pose)
    posture = PostureTask(cost=0.01, gain=0.1)
    posture.set_target(robot.q0)
    tasks += [*hands, torso, posture]
    barrier = SelfCollisionBarrier(n_collision_pairs=n_pairs, d_min=0.01)
    measure = tq.CollisionAvoidanceTask(self_collision=True)
    dt = 0.005
    times, closest = [], np.inf
    for _ in range(steps):
        t0 = time.perf_counter()
        v = pink.solve_ik(
            configuration, tasks, dt, solver="daqp", barriers=[barrier], damping=1e-12
        )
        times.append(time.perf_counter() - t0)
        configuration.integrate_inplace(v, dt)
        cfg.update(configuration.q)
        closest = min(closest, measure.min_distance(cfg))
    error = max(
        np.linalg.norm(
            cfg.get_transform_frame_to_world(h.frame).translation
            - h.transform_target_to_world.translation
        )
        for h in hands
    )
    return {"closest": closest, "error": error, "step_us": float(np.median(times[10:]) * 1e6)}


def run_taskqp_talos(steps: int, method: str) -> dict:
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "tasks" / "talos_self_collision.py"
    scenario = tq.load_scenario(path)
    result = tq.run_scenario(scenario, method, steps=steps)
    cfg = tq.Configuration(scenario.robot, result.q[-1])
    error = max(
        np.linalg.norm(cfg.get_transform_frame_to_world(h.frame).translation - h.target.translation)
        for h in scenario.stack[1].tasks
    )
    return {
        "closest": float(result.metric_values.min()),
        "error": error,
        "step_us": float(np.median(result.solve_time_us[10:])),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=400)
    parser.add_argument("--talos", action="store_true", help="also the Talos scene (slow)")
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
    if args.talos:
        rows = [
            ("taskqp weighted", run_taskqp_talos(args.steps, "weighted")),
            ("taskqp lexicographic", run_taskqp_talos(args.steps, "lexicographic")),
            ("Pink barrier, 887 pairs", run_pink_talos(args.steps, 887)),
            ("Pink barrier, 60 closest", run_pink_talos(args.steps, 60)),
        ]
        print(f"\nTalos {'':21s} {'closest (mm)':>12s} {'hand error (mm)':>16s} {'step (µs)':>10s}")
        for label, r in rows:
            print(
                f"{label:28s} {r['closest'] * 1e3:12.1f} {r['error'] * 1e3:16.1f} "
                f"{r['step_us']:10.0f}"
            )
        print("minimum distance asked: 10 mm")


if __name__ == "__main__":
    main()
