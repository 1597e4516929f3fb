"""Mixed strict hierarchies on every installed backend: fallbacks, refusals, optimality, time.

    python benchmarks/hierarchy_family.py --problems 1000

The family is the test suite's (tests/_hierarchy_family.py: 10 to 40 variables,
2 to 6 levels of full-rank or rank-2 inconsistent equalities, two weighted tasks
or one-sided inequalities, hard rows sometimes, a binding box; all feasible).
For each backend: the share of problems where some level QP had to be re-solved
by an exact backend (``last_result.fallback``), failures (should be none), the
worst relative gap of a level to the independent full-space reference
(tests/_kernel_cases.py) and the median time per solve. DAQP's native
hierarchical mode is run on the same draws with costs ``k/‖aᵢ‖`` (the weighting
it can reproduce) and on the original costs, where it must refuse.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from _hierarchy_family import mixed_problem
from _kernel_cases import DT, gather, level_optimality, well_separated

import taskqp as tq
from taskqp.backends import available_solvers
from taskqp.exceptions import TaskqpError, UnsupportedError
from taskqp.linalg import DEFAULT_EPS


def run(name: str, problems: int, native: bool = False, row_norm: bool = False) -> dict:
    fallbacks = failures = refused = compared = 0
    worst = 0.0
    times = []
    for seed in range(problems):
        p = mixed_problem(seed, row_norm_costs=row_norm)
        options = {"native_hierarchy": True} if native else {}
        solver = tq.Solver(
            p.stack,
            solver=name,
            limits=p.limits,
            constraints=p.constraints,
            **options,
        )
        start = time.perf_counter()
        try:
            v = solver.solve(p.q, DT)
        except UnsupportedError:
            refused += 1
            continue
        except TaskqpError:
            failures += 1
            continue
        times.append(time.perf_counter() - start)
        fallbacks += bool(solver.last_result.fallback)
        g = gather(p.stack, p.constraints, p.limits, p.q, DT)
        if well_separated(g, DEFAULT_EPS):
            opt = level_optimality(g, v)
            gaps = [
                (a - b) / (1.0 + b)
                for a, b in zip(opt.values, opt.optima, strict=True)
                if np.isfinite(b)
            ]
            worst = max([worst, *gaps])
            compared += 1
    return {
        "fallback %": 100.0 * fallbacks / problems,
        "failures": failures,
        "refused": refused,
        "compared": compared,
        "worst gap": worst,
        "median ms": 1e3 * float(np.median(times)) if times else float("nan"),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--problems", type=int, default=300)
    args = parser.parse_args()
    rows = [(name, run(name, args.problems)) for name in available_solvers()]
    rows.append(("daqp native, costs k/‖aᵢ‖", run("daqp", args.problems, True, True)))
    rows.append(("daqp native, random costs", run("daqp", args.problems, True)))
    print(f"{args.problems} problems of the mixed family per backend\n")
    print("| backend | fallback % | failures | refused | compared | worst gap | median ms |")
    print("|---|---|---|---|---|---|---|")
    for name, r in rows:
        print(
            f"| {name} | {r['fallback %']:.1f} | {r['failures']} | {r['refused']} | "
            f"{r['compared']} | {r['worst gap']:.1e} | {r['median ms']:.2f} |"
        )


if __name__ == "__main__":
    main()
