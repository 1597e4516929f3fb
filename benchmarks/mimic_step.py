"""Step time on the Panda with its fingers: plain, Pinocchio mimic joints, hard couplings.

    python benchmarks/mimic_step.py [--steps 2000] [--repeats 5]

The same stack on three models of the same robot: the plain URDF (nq 9, the
fingers free of each other), ``mimic=True`` (Pinocchio's ``JointModelMimic``,
nq 8) and ``mimic="coupling"`` (nq 9, finger 2 held to finger 1 by a hard
row). Level 1 is a frame task on the hand's tool frame, which no mimic joint
moves (its rows come from the kernel's frame batch) or on the right finger,
which the mimic joint moves (its rows come from the task); level 2 a posture
task; the joint position and velocity limits are hard. Reported: the best
over the repeats of the mean time of ``update + solve`` (µs), the default
(compiled) lexicographic method.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pinocchio as pin

import taskqp as tq

DT = 0.01


def step_time(robot: tq.Robot, frame: str, steps: int) -> float:
    """Mean µs of one ``cfg.update`` + ``solver.solve`` at a fixed configuration."""
    cfg = tq.Configuration(robot)
    task = tq.FrameTask(frame)
    pose = cfg.get_transform_frame_to_world(frame)
    task.set_target(pose * pin.exp6(pin.Motion(np.full(6, 0.05))))
    limits = [tq.ConfigurationLimit(), tq.VelocityLimit()]
    solver = tq.Solver([[task], [tq.PostureTask(cost=1e-2)]], limits=limits)
    q = cfg.q
    for _ in range(50):  # warm up: the layout compiles on the first solve
        solver.solve(cfg, DT)
    start = time.perf_counter()
    for _ in range(steps):
        cfg.update(q)
        solver.solve(cfg, DT)
    return (time.perf_counter() - start) / steps * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    robots = {
        "plain (nq 9)": tq.Robot.from_example("panda_with_fingers"),
        "pinocchio mimic (nq 8)": tq.Robot.from_example("panda_with_fingers", mimic=True),
        "couplings (nq 9)": tq.Robot.from_example("panda_with_fingers", mimic="coupling"),
    }
    print(f"{'model':24s} {'panda_hand_tcp':>16s} {'panda_rightfinger':>18s}   (µs/step)")
    for label, robot in robots.items():
        times = [
            min(step_time(robot, frame, args.steps) for _ in range(args.repeats))
            for frame in ("panda_hand_tcp", "panda_rightfinger")
        ]
        print(f"{label:24s} {times[0]:16.1f} {times[1]:18.1f}")


if __name__ == "__main__":
    main()
