"""The README's step table: placo, Pink, mink and taskqp on Talos and Panda, against the targets.

    python benchmarks/run_all.py --readme             # run; write results/step_table.*, README
    python benchmarks/run_all.py --readme --render    # README again from step_table.json

Contenders on Talos (whole body) and Panda (reach), each along the circle and
the target jumps: placo (every task weighted; on Talos also with the soles hard,
shown apart), Pink on daqp and on quadprog, mink, and taskqp weighted and
lexicographic on their default path (``solver=None``). Every contender runs
``--rounds`` times, interleaved, the order reversed every round, from one
parent process (each run in a forked child with a time budget, as
:func:`harness.alternate` does everywhere). The JSON records which taskqp step
ran (:func:`environment.taskqp_path`) and pin's version; the table gives p50,
p95 and p99, taskqp's ratios to placo's weighted step next to the targets, and
every contender's solver failures and steps beyond a limit.
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import compare_pink
import environment
import harness
import problems as pb
import step_report

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
PROBLEMS = tuple(step_report.PROBLEM_NAMES)
PINK_SOLVERS = ("daqp", "quadprog")


def contenders(problem: pb.Problem, log=print) -> list[harness.Runner]:
    """placo (also with hard soles), Pink on daqp and quadprog, mink, taskqp both methods."""
    out: list[harness.Runner] = [
        harness.PinkRunner(problem, s) for s in harness.pink_solvers() if s in PINK_SOLVERS
    ]
    out += compare_pink.other_libraries(problem, log)
    out += [harness.TaskqpRunner(problem, m) for m in harness.taskqp_methods()]
    return out


def run(steps: int, warmup: int, rounds: int, names=PROBLEMS, log=print, command: str = "") -> dict:
    """Time every contender on each problem; the JSON-able results."""
    harness.import_everything()
    start = time.time()
    info = environment.machine()
    path = environment.taskqp_path()
    log(f"taskqp path: {path['path']} (pin {path['pin']}) {path.get('note', '')}")
    chosen = {p.name: p for p in pb.comparison_problems()}
    results = []
    with harness.c_stdout_to_devnull():
        for name in names:
            problem = chosen[name]
            log(f"== {name}")
            summaries = harness.alternate(contenders(problem, log), steps, warmup, rounds, log)
            results.append(
                {
                    "problem": name,
                    "robot": problem.robot,
                    "nv": int(pb.load_robot(problem.robot).model.nv),
                    "summaries": [s.as_dict() for s in summaries],
                }
            )
    info["load_avg_end"] = os.getloadavg()
    info["wall_s"] = round(time.time() - start, 1)
    info["command"] = command or "python benchmarks/run_all.py --readme" + (
        ""
        if (steps, rounds, warmup) == (700, 9, 200)
        else f" --steps {steps} --rounds {rounds} --warmup {warmup}"
    )
    data = {
        "machine": info,
        "taskqp_path": path,
        "settings": {"steps": steps, "rounds": rounds, "warmup": warmup},
        "problems": results,
    }
    data["targets"] = step_report.target_rows(results)
    return data


def write(data: dict, out: Path, readme: Path | None = README) -> None:
    """``step_table.json`` and ``step_table.md`` into ``out``; the README's section if given."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "step_table.json").write_text(json.dumps(data, indent=1, default=float) + "\n")
    block = step_report.readme_block(data)
    (out / "step_table.md").write_text("# Step table\n\n" + block + "\n")
    if readme is not None:
        readme.write_text(step_report.replace_block(readme.read_text(), block))
    print(block)


def main(
    steps: int = 700,
    warmup: int = 200,
    rounds: int = 9,
    render: bool = False,
    out: Path = ROOT / "benchmarks" / "results",
    readme: Path | None = README,
) -> None:
    if render:
        data = json.loads((out / "step_table.json").read_text())
    else:

        def log(msg: str) -> None:
            print(msg, file=sys.stderr, flush=True)

        data = run(steps, warmup, rounds, log=log)
    write(data, out, readme)
