"""Median time of one ``Solver.solve`` on Talos, lexicographic, per backend.

    python benchmarks/step_time.py --steps 500

The compiled kernel (the default, ``solver=None``) and the Python cascade on
DAQP, along the circle and the jump trajectories of :mod:`problems`. Only the
solve is timed (the targets are moved and ``q`` is integrated outside the
clock). A quick before/after figure for changes on the solve path.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import problems as pb

import taskqp as tq


def median_step_us(trajectory: str, solver: str | None, steps: int) -> float:
    problem = pb.talos(trajectory)
    built = pb.build_taskqp(problem)
    stack = pb.taskqp_stack(problem, built)
    ctrl = tq.Solver(stack, method="lexicographic", solver=solver, limits=built.limits)
    cfg = built.configuration
    ctrl.solve(cfg, problem.dt)  # first solve: layout, warm caches
    times = np.empty(steps)
    for k in range(steps):
        built.set_time(k * problem.dt)
        t0 = time.perf_counter()
        v = ctrl.solve(cfg, problem.dt)
        times[k] = time.perf_counter() - t0
        cfg.integrate_inplace(v, problem.dt)
    return float(np.median(times)) * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=500)
    args = parser.parse_args()
    print("| problem | solver | median step (µs) |")
    print("|---|---|---:|")
    for trajectory in ("circle", "jump"):
        for solver in (None, "daqp"):
            us = median_step_us(trajectory, solver, args.steps)
            name = solver or "kernel (default)"
            print(f"| talos/{trajectory} lexicographic | {name} | {us:.1f} |")


if __name__ == "__main__":
    main()
