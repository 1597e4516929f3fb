"""Where a compiled taskqp step goes: kinematics, rows, box, kernel and the rest.

    python benchmarks/compiled_split.py --steps 1500

For each problem and method the script steps the trajectory with the compiled
kernel called from Python (``one_call=False``: the path of an install without the
one-call step, ``taskqp._step``) and, after each timed step, times each piece once
more at the same state: the frame rows written by the kernel, the limits' box,
the rest of the layout's fill (other tasks, checks) and the kernel call alone.
Medians over the steps, µs. The pieces are re-run at a warm state, so they sum
to a little less than the step.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import problems as pb

from taskqp.limits.box import combine_limits


def split(problem: pb.Problem, method: str, steps: int) -> dict[str, float]:
    # The kernel called from Python (its pieces are timed here); the one-call step's
    # split is benchmarks/one_call_step.py's.
    solver, built = pb.method_solver(problem, method, one_call=False)
    cfg = built.configuration
    solver.solve(cfg, problem.dt)
    impl = solver._impl
    engine = impl._cascade if method == "lexicographic" else impl._weighted
    out: dict[str, list[float]] = {
        k: [] for k in ("step", "integrate", "fill", "frame rows", "box", "kernel")
    }
    clock = time.perf_counter
    for k in range(steps):
        built.set_time(k * problem.dt)
        t0 = clock()
        v = solver.solve(cfg, problem.dt)
        t1 = clock()
        cfg.integrate_inplace(v, problem.dt)
        t2 = clock()
        out["step"].append(t2 - t0)
        out["integrate"].append(t2 - t1)
        layout = solver.layout
        t0 = clock()
        layout.fill(cfg, problem.dt)
        out["fill"].append(clock() - t0)
        if layout._frames is not None:
            t0 = clock()
            layout._frames.fill(cfg, problem.dt)
            out["frame rows"].append(clock() - t0)
        t0 = clock()
        combine_limits(layout._order, layout.limits, cfg, problem.dt)
        out["box"].append(clock() - t0)
        t0 = clock()
        engine.solve()
        out["kernel"].append(clock() - t0)
    return {k: float(np.median(v)) * 1e6 for k, v in out.items() if v}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=1500)
    args = parser.parse_args()
    rows = []
    for problem in (pb.talos("circle"), pb.talos("jump"), pb.panda("circle")):
        for method in ("weighted", "lexicographic"):
            s = split(problem, method, args.steps)
            rest = s["step"] - s["integrate"] - s["fill"] - s["kernel"]
            rows.append((problem.name, method, s, rest))
    print(
        "| problem | method | step | integrate (kinematics) | fill: frame rows | fill: box "
        "| fill: other rows, checks | kernel | solver, result |"
    )
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|")
    for name, method, s, rest in rows:
        other = s["fill"] - s.get("frame rows", 0.0) - s["box"]
        print(
            f"| {name} | {method} | {s['step']:.0f} | {s['integrate']:.0f} | "
            f"{s.get('frame rows', 0.0):.0f} | {s['box']:.0f} | {other:.0f} | "
            f"{s['kernel']:.0f} | {rest:.0f} |"
        )


if __name__ == "__main__":
    main()
