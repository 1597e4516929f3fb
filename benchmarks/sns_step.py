"""Step time of Saturation in the Null Space next to the lexicographic cascade's.

    python benchmarks/sns_step.py --steps 1000 --out benchmarks/results/sns_step.md

On the harness problems (planar 7-link, Panda, Talos; the moving target's
circle and jump), each step is timed for ``method="sns"`` (Python, no QP),
the compiled cascade (``method="lexicographic"``, the default kernel) and the
Python cascade on DAQP (``solver="daqp"``), *interleaved*: at every step each
of the three solves from its own configuration, in turn, so that a load spike
of the shared machine falls on all of them. ``Solver.solve`` alone is timed
(the integration and the checks are not). Besides the median, 95th and 99th
percentiles in µs, the table gives how often SNS saturated a joint and the
smallest task scale it used, so that a reader sees whether the limits bound.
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

import taskqp as tq

#: (label, Solver arguments) of the three formulations timed side by side.
METHODS = (
    ("sns", {"method": "sns"}),
    ("lexicographic, kernel", {"method": "lexicographic"}),
    ("lexicographic, daqp (Python)", {"method": "lexicographic", "solver": "daqp"}),
)


def _problems() -> list[pb.Problem]:
    return [
        pb.planar(7, "circle"),
        pb.planar(7, "jump"),
        pb.panda("circle"),
        pb.panda("jump"),
        pb.talos("circle"),
    ]


def run(problem: pb.Problem, steps: int, warmup: int) -> list[dict]:
    """Interleaved timed steps of every method on ``problem``; one summary per method."""
    runs = []
    for label, kwargs in METHODS:
        built = pb.build_taskqp(problem)
        solver = tq.Solver(pb.taskqp_stack(problem, built), limits=built.limits, **kwargs)
        runs.append({"label": label, "built": built, "solver": solver, "times": []})
    saturated_steps, min_scale = 0, 1.0
    for k in range(warmup + steps):
        for r in runs:
            built, solver = r["built"], r["solver"]
            built.set_time(k * problem.dt)
            t0 = time.perf_counter_ns()
            v = solver.solve(built.configuration, problem.dt)
            elapsed = time.perf_counter_ns() - t0
            if k >= warmup:
                r["times"].append(elapsed / 1e3)
                if solver.method == "sns":
                    levels = solver.last_result.levels
                    saturated_steps += any(level.saturated for level in levels)
                    min_scale = min(min_scale, *(level.scale for level in levels))
            built.configuration.integrate_inplace(v, problem.dt)
    out = []
    for r in runs:
        t = np.array(r["times"])
        out.append(
            {
                "problem": problem.name,
                "nv": runs[0]["built"].configuration.nv,
                "method": r["label"],
                "median": float(np.median(t)),
                "p95": float(np.percentile(t, 95)),
                "p99": float(np.percentile(t, 99)),
            }
        )
    out[0]["saturated"] = saturated_steps / steps
    out[0]["min_scale"] = min_scale
    return out


def table(rows: list[dict]) -> str:
    lines = [
        "| problem | nv | method | median µs | p95 µs | p99 µs | SNS: steps saturated, min scale |",
        "|---|---:|---|---:|---:|---:|---|",
    ]
    for row in rows:
        extra = (
            f"{100 * row['saturated']:.0f} %, {row['min_scale']:.2f}" if "saturated" in row else ""
        )
        lines.append(
            f"| {row['problem']} | {row['nv']} | {row['method']} | {row['median']:.0f} | "
            f"{row['p95']:.0f} | {row['p99']:.0f} | {extra} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--warmup", type=int, default=50)
    parser.add_argument("--out", type=Path, help="write the table as Markdown here")
    args = parser.parse_args()
    rows = [row for problem in _problems() for row in run(problem, args.steps, args.warmup)]
    text = table(rows)
    print(text)
    if args.out:
        load = ", ".join(f"{x:.1f}" for x in os.getloadavg())
        header = (
            "# SNS step time next to the lexicographic cascade's\n\n"
            f"`python benchmarks/sns_step.py --steps {args.steps} --out {args.out}`: "
            f"`Solver.solve` µs per step, {args.steps} steps after {args.warmup} of warm-up, "
            "the three methods interleaved step by step on the same trajectory. "
            f"{os.cpu_count()} cores, load average {load} when it ended.\n\n"
        )
        args.out.write_text(header + text + "\n")


if __name__ == "__main__":
    main()
