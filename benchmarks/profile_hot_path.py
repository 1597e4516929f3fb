"""Profile taskqp's hot path (one solve + integrate per step) on Panda and Talos.

    python benchmarks/profile_hot_path.py --steps 2000 --out benchmarks/results

For each problem and method, runs the closed loop under cProfile and writes
the top functions by own time and by cumulative time (text), and, if
pyinstrument is installed, its call tree (``profile_<problem>_<method>.txt``).
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import harness
import problems as pb

PROBLEMS = {"panda": pb.panda, "talos": pb.talos}


def _loop(runner: harness.Runner, steps: int) -> None:
    dt = runner.problem.dt
    for k in range(steps):
        runner.set_time(k * dt)
        runner.integrate(runner.solve())


def profile_one(problem: pb.Problem, method: str, solver: str | None, steps: int) -> dict:
    runner = harness.TaskqpRunner(problem, method, solver)
    runner.reset()
    _loop(runner, 50)  # warm up (imports, workspaces)
    prof = cProfile.Profile()
    prof.enable()
    _loop(runner, steps)
    prof.disable()
    text = {}
    for key in ("tottime", "cumulative"):
        buf = io.StringIO()
        pstats.Stats(prof, stream=buf).strip_dirs().sort_stats(key).print_stats(25)
        text[key] = buf.getvalue()
    tree = ""
    try:
        from pyinstrument import Profiler

        runner.reset()
        _loop(runner, 50)
        p = Profiler(interval=0.0002)
        p.start()
        _loop(runner, steps)
        p.stop()
        tree = p.output_text(unicode=True, color=False, show_all=False)
    except ImportError:
        pass
    return {
        "cprofile_tottime": text["tottime"],
        "cprofile_cumulative": text["cumulative"],
        "pyinstrument": tree,
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--problems", nargs="*", default=["panda", "talos"])
    parser.add_argument("--methods", nargs="*", default=["weighted", "lexicographic", "nullspace"])
    parser.add_argument("--trajectory", default="jump")
    parser.add_argument("--solver", default=None)
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    for name in args.problems:
        problem = PROBLEMS[name](args.trajectory)
        for method in args.methods:
            if method not in tq_methods():
                continue
            res = profile_one(problem, method, args.solver, args.steps)
            path = args.out / f"profile_{name}_{method}.txt"
            path.write_text(
                f"# {problem.name} {method} ({args.steps} steps)\n\n## cProfile by own time\n"
                + res["cprofile_tottime"]
                + "\n## cProfile by cumulative time\n"
                + res["cprofile_cumulative"]
                + "\n## pyinstrument\n"
                + res["pyinstrument"]
            )
            print(f"wrote {path}")


def tq_methods() -> list[str]:
    return [*harness.taskqp_methods(), "nullspace"]


if __name__ == "__main__":
    main()
