"""Time of one ``Solver.solve`` on Talos, lexicographic, per backend: p50 / p95 / p99.

    python benchmarks/step_time.py --steps 500

The default path (``solver=None``: the compiled kernel, or the one-call compiled
step where this install has it; the first line says which, with pin's version)
and the Python cascade on DAQP, along the circle and the jump trajectories of
:mod:`problems`. Only the solve is timed (the targets are moved and ``q`` is
integrated outside the clock). A quick before/after figure for changes on the
solve path; ``run_all.py --readme`` is the comparison with the other libraries.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import environment
import problems as pb

import taskqp as tq


def step_us(trajectory: str, solver: str | None, steps: int) -> np.ndarray:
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
    return times * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=500)
    args = parser.parse_args()
    path = environment.taskqp_path()
    print(
        f"default path: {path['path']}, pin {path['pin']}"
        + (f" ({path['note']})" if path["note"] else "")
    )
    print()
    print("| problem | solver | p50 (µs) | p95 (µs) | p99 (µs) |")
    print("|---|---|---:|---:|---:|")
    for trajectory in ("circle", "jump"):
        for solver in (None, "daqp"):
            us = step_us(trajectory, solver, args.steps)
            p50, p95, p99 = np.percentile(us, (50, 95, 99))
            name = solver or "default"
            print(
                f"| talos/{trajectory} lexicographic | {name} | {p50:.1f} | {p95:.1f} | {p99:.1f} |"
            )


if __name__ == "__main__":
    main()
