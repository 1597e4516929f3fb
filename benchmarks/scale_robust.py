"""Badly scaled stacks: how many solves are right, at row scales 1e±3, 1e±6 and 1e±9.

The cases and the independent check are those of ``tests/test_scale_robust.py``
(``tests/_scale_cases.py``): random LinearTask / LinearInequalityTask levels
with rows scaled one by one, zero and duplicated rows, rank-1 levels, free and
one-sided bounds, hard rows that keep ``v = 0``, and a velocity box of 1e-9 to
1e3. Each case is solved by both methods on the compiled kernel (``solver=None``)
and on the Python formulations with DAQP (``solver="daqp"``).

    python benchmarks/scale_robust.py --cases 240 [--markdown]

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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=240, help="cases per spread")
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--markdown", action="store_true", help="print a markdown table")
    parser.add_argument("--verbose", action="store_true", help="print every failure")
    args = parser.parse_args()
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
