"""Badly scaled stacks: how many solves are right, at row scales 1e±3, 1e±6 and 1e±9.

The cases and the independent check are those of ``tests/test_scale_robust.py``
(``tests/_scale_cases.py``): random LinearTask / LinearInequalityTask levels
with rows scaled one by one, zero and duplicated rows, rank-1 levels, free and
one-sided bounds, hard rows that keep ``v = 0``, and a velocity box of 1e-9 to
1e3. Each case is solved by both methods on the compiled kernel (``solver=None``)
and on the Python formulations with DAQP (``solver="daqp"``).

    python benchmarks/scale_robust.py --cases 240 [--markdown]
    python benchmarks/scale_robust.py --step-time   # Talos/Panda medians (µs), kernel

prints, per spread, method and path, how many solves were right, broke a limit
or hard row (relative to its own size), left a level (or the weighted objective)
worse than the independent optimum, or raised (by exception class).
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from _scale_cases import run_case, scaled_case

SPREADS = (3.0, 6.0, 9.0)
PATHS = (
    ("lexicographic", None),
    ("lexicographic", "daqp"),
    ("weighted", None),
    ("weighted", "daqp"),
)


def step_times(steps: int, rounds: int) -> dict[tuple[str, str], float]:
    """Median ``Solver.solve`` (µs) on the Talos and Panda circle stacks, kernel path.

    The four solvers advance in turn, ``steps`` steps each per round, so that the
    machine's noise falls on all of them alike; only the solve is timed.
    """
    import time

    import numpy as np

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import problems as pb

    import taskqp as tq

    runs = {}
    for robot in ("talos", "panda"):
        for method in ("lexicographic", "weighted"):
            problem = pb.talos("circle") if robot == "talos" else pb.panda("circle")
            built = pb.build_taskqp(problem)
            ctrl = tq.Solver(pb.taskqp_stack(problem, built), method=method, limits=built.limits)
            ctrl.solve(built.configuration, problem.dt)
            runs[(robot, method)] = (problem, built, ctrl, [], [0])
    for _ in range(rounds):
        for problem, built, ctrl, times, k in runs.values():
            cfg = built.configuration
            for _ in range(steps):
                built.set_time(k[0] * problem.dt)
                t0 = time.perf_counter()
                v = ctrl.solve(cfg, problem.dt)
                times.append(time.perf_counter() - t0)
                cfg.integrate_inplace(v, problem.dt)
                k[0] += 1
            assert ctrl.last_result is None or ctrl.last_result.fallback is None
    return {key: float(np.median(run[3])) * 1e6 for key, run in runs.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=240, help="cases per spread")
    parser.add_argument(
        "--step-time",
        action="store_true",
        help="instead, median step times (µs) of the Talos and Panda stacks on the kernel",
    )
    parser.add_argument("--steps", type=int, default=200, help="--step-time: steps per round")
    parser.add_argument("--rounds", type=int, default=5, help="--step-time: rounds")
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--markdown", action="store_true", help="print a markdown table")
    parser.add_argument("--verbose", action="store_true", help="print every failure")
    args = parser.parse_args()
    if args.step_time:
        for (robot, method), us in step_times(args.steps, args.rounds).items():
            print(f"{robot} {method} {us:.1f}")
        return
    rows = []
    for spread in SPREADS:
        counts = {path: Counter() for path in PATHS}
        unsolved = Counter()
        for seed in range(args.first_seed, args.first_seed + args.cases):
            case = scaled_case(seed, spread)
            for method, solver in PATHS:
                out = run_case(case, method, solver)
                counts[(method, solver)][out.kind] += 1
                unsolved[(method, solver)] += out.unsolved_references
                if args.verbose and out.kind != "ok":
                    print(
                        f"1e±{spread:g} seed {seed} {method} {solver or 'kernel'}: "
                        f"{out.kind} {out.detail}"
                    )
        for path in PATHS:
            c = counts[path]
            raised = ", ".join(
                f"{k} {n}"
                for k, n in sorted(c.items())
                if k not in ("ok", "broken", "suboptimal", "reported unsolved")
            )
            rows.append(
                (
                    spread,
                    path,
                    c["ok"],
                    c["broken"],
                    c["suboptimal"],
                    c["reported unsolved"],
                    raised or "0",
                    unsolved[path],
                    args.cases,
                )
            )
    if args.markdown:
        print(
            "| rows | method | path | right | limit or hard row broken | suboptimal "
            "| unsolved, reported | raised | references unsolved |"
        )
        print("|---|---|---|---:|---:|---:|---:|---|---:|")
        for spread, (method, solver), ok, broken, sub, rep, raised, uns, n in rows:
            print(
                f"| 1e±{spread:g} | {method} | {solver or 'kernel'} | {ok}/{n} | {broken} | {sub} "
                f"| {rep} | {raised} | {uns} |"
            )
    else:
        for spread, (method, solver), ok, broken, sub, rep, raised, uns, n in rows:
            print(
                f"1e±{spread:g} {method:13s} {solver or 'kernel':7s} right {ok}/{n} "
                f"broken {broken} "
                f"suboptimal {sub} reported-unsolved {rep} raised {raised} (unsolved refs {uns})"
            )


if __name__ == "__main__":
    main()
