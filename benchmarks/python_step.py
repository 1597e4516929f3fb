"""Per-step and per-QP cost of the Python formulations on a named backend.

    python benchmarks/python_step.py --steps 500 --solver daqp

Prints the median and 90th percentile µs per control step of the
lexicographic (fast path on and off) and weighted formulations on Talos and
Panda (circle), then the µs per ``Backend.solve`` call (best of 25 rounds) on
40 level QPs captured from the Talos (jump) cascade with ``fast_path=False``.
These are the paths that pay the backend interface's per-call overhead (the
result object and the shared checks); the compiled kernel does not
(``benchmarks/compiled_split.py``).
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
from taskqp.backends import get_backend


def _solver(problem: pb.Problem, method: str, solver: str, fast_path: bool) -> tuple:
    options = {"fast_path": fast_path} if method == "lexicographic" else {}
    s, built = pb.method_solver(problem, method, solver=solver, **options)
    return built, s


def step_times(problem: pb.Problem, method: str, solver: str, fast_path: bool, steps: int):
    built, s = _solver(problem, method, solver, fast_path)
    cfg = built.configuration
    s.solve(cfg, problem.dt)
    times = []
    for k in range(steps):
        built.set_time(k * problem.dt)
        t0 = time.perf_counter()
        v = s.solve(cfg, problem.dt)
        times.append(time.perf_counter() - t0)
        cfg.integrate_inplace(v, problem.dt)
    return float(np.median(times)) * 1e6, float(np.percentile(times, 90)) * 1e6


def call_time(solver: str) -> tuple[float, int, int]:
    """µs per Backend.solve on level QPs of a Talos cascade (best of 25 rounds)."""
    caught = []
    backend_class = type(get_backend(solver))

    class Spy(backend_class):  # records the QPs the cascade hands its backend
        def solve(self, qp, slot=0, level=None, trusted=False):
            caught.append((qp, slot, level))
            return super().solve(qp, slot, level, trusted)

    problem = pb.talos("jump")
    built = pb.build_taskqp(problem)
    stack = pb.taskqp_stack(problem, built)
    s = tq.Solver(stack, limits=built.limits, solver=Spy(), fast_path=False)
    cfg = built.configuration
    for k in range(60):
        built.set_time(k * problem.dt)
        cfg.integrate_inplace(s.solve(cfg, problem.dt), problem.dt)
    qps = caught[-40:]
    fresh = get_backend(solver)
    for qp, slot, level in qps:
        fresh.solve(qp, slot=slot, level=level, trusted=True)
    best = np.inf
    for _ in range(25):
        t0 = time.perf_counter()
        for _ in range(20):
            for qp, slot, level in qps:
                fresh.solve(qp, slot=slot, level=level, trusted=True)
        best = min(best, (time.perf_counter() - t0) / (20 * len(qps)))
    sizes = [qp.n for qp, _, _ in qps]
    return best * 1e6, min(sizes), max(sizes)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=500)
    parser.add_argument("--solver", default="daqp", help="a Python backend's name")
    args = parser.parse_args()
    print("| problem | method | fast_path | median µs/step | p90 µs/step |")
    print("|---|---|---|---:|---:|")
    for name, problem in (("talos/circle", pb.talos()), ("panda/circle", pb.panda())):
        for method, fast_path in (
            ("lexicographic", True),
            ("lexicographic", False),
            ("weighted", True),
        ):
            median, p90 = step_times(problem, method, args.solver, fast_path, args.steps)
            shown = fast_path if method == "lexicographic" else "-"
            print(f"| {name} | {method} | {shown} | {median:.1f} | {p90:.1f} |")
    per_call, n_min, n_max = call_time(args.solver)
    print(
        f"\n{args.solver}: {per_call:.2f} µs per Backend.solve (best of 25 rounds) on 40 "
        f"level QPs of a Talos cascade, n = {n_min}..{n_max}"
    )


if __name__ == "__main__":
    main()
