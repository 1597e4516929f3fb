"""Time a collision-avoidance constraint adds to a control step, with the pairs it holds.

    python benchmarks/collision_step.py [--steps 300] [--solver kernel]

Two scenes, each run twice from the same start with the same tasks, with and
without ``CollisionAvoidanceTask`` as a hard constraint (lexicographic and
weighted methods):

- Panda: self-collision plus 3 obstacles (a sphere, a box, the table top as a
  half-space), the hand moving between targets near them;
- Talos: self-collision (887 pairs after the SRDF), both hands brought
  in front of the torso.

Reported per scene: mean and median step time (µs) with and without the
constraint, their difference, the pairs checked, the mean number of distance
queries (pairs the broad phase could not rule out) and of pairs inside dᵢ
(the rows), and the smallest distance over the run. The step time covers
the task's distance queries, its rows and the solve (``Solver.solve``), not
the integration.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pinocchio as pin

import taskqp as tq

DT = 0.01


def panda_scene() -> tuple[tq.Robot, list, list, callable, tq.CollisionAvoidanceTask]:
    robot = tq.Robot.from_example("panda")
    cfg = tq.Configuration(robot)
    home = cfg.get_transform_frame_to_world("panda_hand_tcp")
    obstacles = [
        tq.Sphere(home.translation + np.array([0.15, 0.1, 0.0]), 0.06, name="ball"),
        tq.Box(pin.SE3(np.eye(3), home.translation + np.array([0.0, -0.25, 0.0])), [0.1] * 3),
        tq.HalfSpace(offset=0.0, name="table"),
    ]
    hand = tq.FrameTask("panda_hand_tcp", home, position_cost=1.0, orientation_cost=0.2, gain=0.3)
    posture = tq.PostureTask(cost=0.01, gain=0.1)
    goals = [home.translation + np.array(d) for d in ([0.3, 0.1, -0.1], [0.0, -0.3, -0.45])]

    def update(t: float) -> None:
        target = home.copy()
        target.translation = goals[int(t) % 2]
        hand.set_target(target)

    collision = tq.CollisionAvoidanceTask(
        obstacles=obstacles,
        geometries=None,
        safety_distance=0.02,
        influence_distance=0.08,
        gain=0.4,
    )
    return (
        robot,
        [[hand], [posture]],
        [tq.ConfigurationLimit(), tq.VelocityLimit()],
        update,
        collision,
    )


def talos_scene() -> tuple[tq.Robot, list, list, callable, tq.CollisionAvoidanceTask]:
    robot = tq.Robot.from_example("talos")
    cfg = tq.Configuration(robot)
    feet = [
        tq.FrameTask(f, None, position_cost=10.0, orientation_cost=10.0, name=f)
        for f in ("left_sole_link", "right_sole_link")
    ]
    for foot in feet:
        foot.set_target_from_configuration(cfg)
    com = tq.ComTask(cost=1.0)
    com.set_target(cfg.get_com_in_world())
    hands = []
    torso = cfg.get_transform_frame_to_world("torso_2_link")
    for side, y in (("left", -0.1), ("right", 0.1)):
        task = tq.FrameTask(
            f"gripper_{side}_base_link", None, position_cost=1.0, orientation_cost=0.0, gain=0.02
        )
        target = cfg.get_transform_frame_to_world(task.frame)
        target.translation = torso.translation + np.array([0.3, y, 0.0])  # the hands cross
        task.set_target(target)
        hands.append(task)
    posture = tq.PostureTask(cost=0.01, gain=0.1)

    def update(t: float) -> None:
        pass

    collision = tq.CollisionAvoidanceTask(safety_distance=0.005, influence_distance=0.05, gain=3.0)
    limits = [tq.ConfigurationLimit(), tq.VelocityLimit()]
    return robot, [[*feet, com], hands, [posture]], limits, update, collision


def run(scene, method: str, solver: str, steps: int, with_collision: bool) -> dict:
    robot, levels, limits, update, collision = scene()
    cfg = tq.Configuration(robot)
    constraints = [collision] if with_collision else []
    control = tq.Solver(
        tq.Stack(levels), method=method, solver=solver, limits=limits, constraints=constraints
    )
    times, cpu, rows, candidates, closest = [], [], [], [], np.inf
    for k in range(steps):
        update(k * DT)
        c0, t0 = time.thread_time_ns(), time.perf_counter_ns()
        v = control.solve(cfg, DT)
        times.append(time.perf_counter_ns() - t0)
        cpu.append(time.thread_time_ns() - c0)
        if with_collision:
            rows.append(len(collision._active))
            candidates.append(collision.queries)
        cfg.integrate_inplace(v, DT)
        closest = min(closest, collision.min_distance(cfg))
    wall = np.array(times[10:]) * 1e-3  # µs; the first steps compile layouts and load meshes
    return {
        "wall": wall,
        "cpu": np.array(cpu[10:]) * 1e-3,
        "rows": float(np.mean(rows)) if rows else 0.0,
        "candidates": float(np.mean(candidates)) if candidates else 0.0,
        "pairs": collision._scene.n_pairs if collision._scene else 0,
        "closest": closest,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--rounds", type=int, default=5, help="interleaved runs with and without")
    parser.add_argument("--solver", default="kernel")
    parser.add_argument("--methods", nargs="+", default=["lexicographic", "weighted"])
    parser.add_argument("--scenes", nargs="+", default=["panda", "talos"])
    args = parser.parse_args()
    scenes = {"panda": panda_scene, "talos": talos_scene}
    for name in args.scenes:
        for method in args.methods:
            rounds = [
                (
                    run(scenes[name], method, args.solver, args.steps, False),
                    run(scenes[name], method, args.solver, args.steps, True),
                )
                for _ in range(args.rounds)
            ]
            on = rounds[-1][1]

            def stat(side: int, clock: str, q: float, rounds: list = rounds) -> float:
                # The median over rounds of each round's quantile (rounds spread by load).
                return float(np.median([np.percentile(r[side][clock], q) for r in rounds]))

            added = {q: stat(1, "wall", q) - stat(0, "wall", q) for q in (50, 95, 99)}
            added_cpu = stat(1, "cpu", 50) - stat(0, "cpu", 50)
            spread = [np.median(r[1]["wall"]) - np.median(r[0]["wall"]) for r in rounds]
            print(
                f"{name} {method} {args.solver}: median step {stat(0, 'wall', 50):.0f} → "
                f"{stat(1, 'wall', 50):.0f} µs (+{added[50]:.0f}; CPU time +{added_cpu:.0f}; "
                f"rounds +{min(spread):.0f}..+{max(spread):.0f}), p95 +{added[95]:.0f}, "
                f"p99 +{added[99]:.0f}; {on['pairs']} pairs, {on['candidates']:.1f} distance "
                f"queries, {on['rows']:.1f} inside dᵢ; closest {on['closest'] * 1e3:.1f} mm "
                f"with, {rounds[-1][0]['closest'] * 1e3:.1f} mm without"
            )


if __name__ == "__main__":
    main()
