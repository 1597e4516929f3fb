"""A step timed alone and timed inside the README table's harness, placo beside taskqp.

    python benchmarks/step_gap.py --rounds 3 --steps 700

The README's table (``run_all.py --readme``) times each step inside the harness
(``timing.timed_run``): between two timed steps it checks the limits, measures the
tracking error with Pinocchio and records the CPU time, untimed. This script times
the same runners both that way and in a bare loop (set the targets, then time solve
and integrate, nothing else between the steps), interleaved per round, and prints
the medians (µs) of each and their difference. The difference is what the work
between steps costs the next step (the caches it evicts, the harness's own
``isfinite`` check of ``v``): about the same for every contender, so it weighs most
on the one whose step is shortest.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import problems as pb
import runners
import timing


def bare_loop(runner: runners.Runner, steps: int, warmup: int) -> float:
    """Median µs of solve + integrate with nothing but the target update between steps."""
    runner.reset()
    dt = runner.problem.dt
    times = np.empty(steps)
    clock = time.perf_counter
    for k in range(warmup + steps):
        runner.set_time(k * dt)
        t0 = clock()
        runner.integrate(runner.solve())
        if k >= warmup:
            times[k - warmup] = clock() - t0
    return float(np.median(times) * 1e6)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=700)
    parser.add_argument("--warmup", type=int, default=200)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    from compare_placo import PlacoRunner  # the bench environment's placo

    print(f"load at the start: {os.getloadavg()[0]:.1f}")
    print()
    print("| problem | contender | bare loop p50 | in the harness p50 | difference |")
    print("|---|---|---:|---:|---:|")
    for problem in (pb.panda("circle"), pb.talos("circle")):
        contenders = {
            "placo": PlacoRunner(problem),
            "taskqp weighted": runners.TaskqpRunner(problem, "weighted"),
            "taskqp lexicographic": runners.TaskqpRunner(problem, "lexicographic"),
        }
        bare: dict[str, list[float]] = {name: [] for name in contenders}
        harness: dict[str, list[float]] = {name: [] for name in contenders}
        for _ in range(args.rounds):
            for name, runner in contenders.items():
                bare[name].append(bare_loop(runner, args.steps, args.warmup))
                record = timing.timed_run(runner, args.steps, args.warmup)
                harness[name].append(float(np.median(record.times_us)))
        for name in contenders:
            a, b = float(np.median(bare[name])), float(np.median(harness[name]))
            print(f"| {problem.name} | {name} | {a:.1f} | {b:.1f} | {b - a:+.1f} |")


if __name__ == "__main__":
    main()
