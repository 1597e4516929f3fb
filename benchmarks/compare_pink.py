"""taskqp side by side with Pink, placo and mink on the same problems, in one process.

    python benchmarks/compare_pink.py --steps 2000 --problems panda/circle talos/jump

Each contender (Pink with every installed solver; placo, and on Talos placo
with the soles hard; mink; taskqp weighted and lexicographic on every backend;
taskqp's closed form; a bare numpy pinv step) runs the same trajectory from
the same posture, interleaved over several rounds. placo and mink are
optional: when one does not import, it is skipped with a note. Reports
median/p95/p99 µs per step, the time split, failures, limit violations,
tracking error and cross-checks.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import compare_mink
import compare_placo
import contest
import harness
import problems as pb

_NOTED: set[str] = set()


def _note_once(key: str, message: str, log=print) -> None:
    if key not in _NOTED:
        _NOTED.add(key)
        log(message)


def other_libraries(problem: pb.Problem, log=print) -> list[harness.Runner]:
    """placo and mink runners for ``problem``; a library that does not import is skipped."""
    out: list[harness.Runner] = []
    for name, module in (("placo", compare_placo), ("mink", compare_mink)):
        ok, why = module.available()
        if ok:
            out += module.runners(problem)
        else:
            _note_once(name, f"note: {name} is not importable ({why}); skipping it", log)
    return out


def contenders(problem: pb.Problem, quick: bool = False, log=print) -> list[harness.Runner]:
    """Every runner for a problem: Pink × solvers, placo, mink, taskqp × methods × backends,
    closed forms."""
    out: list[harness.Runner] = [harness.PinkRunner(problem, s) for s in harness.pink_solvers()]
    out += other_libraries(problem, log)
    backends = harness.taskqp_solvers()
    for method in harness.taskqp_methods():
        for backend in backends or [None]:
            out.append(harness.TaskqpRunner(problem, method, backend))
    out.append(harness.TaskqpRunner(problem, "nullspace"))
    out.append(harness.NumpyPinvRunner(problem))
    if quick:
        keep = {"pink daqp", "pink quadprog"}
        out = [r for r in out if r.family != "pink" or r.label in keep]
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--warmup", type=int, default=200)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--split-steps", type=int, default=500)
    parser.add_argument("--check-every", type=int, default=10)
    parser.add_argument("--problems", nargs="*", default=None)
    parser.add_argument("--quick", action="store_true", help="Pink with daqp and quadprog only")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    chosen = pb.comparison_problems()
    if args.problems:
        chosen = [p for p in chosen if p.name in args.problems]
    counts = (args.steps, args.warmup, args.rounds, args.split_steps, args.check_every)
    results = [contest.compare(p, *counts, contenders(p, args.quick)) for p in chosen]
    if args.json:
        args.json.write_text(json.dumps(results, indent=1))
    from report import comparison_markdown

    print(comparison_markdown(results))


if __name__ == "__main__":
    main()
