"""Every benchmark in one command: side by side with Pink, placo and mink, scaling, targets.

    python benchmarks/run_all.py --steps 2000 --out benchmarks/results
    python benchmarks/run_all.py --readme      # only the README's step table (step_table.py)

Writes ``results.md`` (tables), ``summary.md`` (what the README quotes),
``results.json`` (every number), ``scaling.png`` and ``machine.json`` into
``--out``. placo and mink are optional: one that does not import is skipped
with a note. Timings are wall-clock medians on a shared
machine: read the round-to-round spread before trusting a digit.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import compare_pink
import contest
import environment
import harness
import problems as pb
import report
import scaling
import step_report
import step_table


def machine() -> dict:
    """CPU, core count, load, versions, and which taskqp step ran (:mod:`environment`)."""
    info = environment.machine()
    info["taskqp_path"] = environment.taskqp_path()
    return info


def targets(results: list[dict], scale: dict | None) -> list[dict]:
    """The issue's targets, each with the measured value and whether it holds."""
    by_name = {r["problem"]: r for r in results}
    rows = []

    def ratio(problem: str, method: str, family: str, ref_method: str | None) -> float | None:
        res = by_name.get(problem)
        if res is None:
            return None
        summaries = [_S(s) for s in res["summaries"]]
        ref = contest.best(summaries, family, ref_method)
        mine = contest.best(summaries, "taskqp", method)
        if ref is None or mine is None:
            return None
        return mine.median_us / ref.median_us

    # Against placo's weighted step (the field's fastest peer): step_report's targets.
    for traj in ("circle", "jump"):
        for (robot, method), (limit, _) in step_report.RATIO_TARGETS.items():
            problem = f"{robot}/{traj}"
            value = ratio(problem, method, "placo", "weighted")
            if value is None:
                continue  # problem or contender not in this run
            rows.append(
                {
                    "target": f"{problem} {method} ≤ {limit}× placo weighted",
                    "value": value,
                    "met": value <= limit,
                }
            )
    for res in results:
        if res["problem"] not in step_report.PROBLEM_NAMES:
            continue
        for method in ("weighted", "lexicographic"):
            s = contest.best([_S(d) for d in res["summaries"]], "taskqp", method)
            if s is not None and s.median_us == s.median_us:
                value = s.p99_us / s.median_us
                rows.append(
                    {
                        "target": f"{res['problem']} {method} ({s.solver or 'default'}) "
                        f"p99 ≤ {step_report.TAIL_TARGET:.0f}× p50",
                        "value": value,
                        "met": value <= step_report.TAIL_TARGET,
                    }
                )
    for res in results:
        # Circles only: on a jump the unlimited closed forms leave the workspace (no limits).
        if res.get("closed_form_vs_numpy") is not None and res["trajectory"] == "circle":
            value = res["closed_form_vs_numpy"]
            rows.append(
                {
                    "target": f"{res['problem']} closed form ≤ 1.0× numpy pinv step",
                    "value": value,
                    "met": value <= 1.0,
                }
            )
    if scale and "lexicographic" in scale["fits"]["levels"]:
        fit = scale["fits"]["levels"]["lexicographic"]
        # "At most linear": t(8)/t(1) must not exceed 8, and the log–log exponent must be ≤ 1.
        rows.append(
            {
                "target": "lexicographic cost grows at most linearly with levels "
                "(log–log exponent ≤ 1)",
                "value": fit["loglog_exponent"],
                "met": fit["loglog_exponent"] <= 1.0,
            }
        )
    fails = viols = 0
    for res in results:
        for s in res["summaries"]:
            if s["family"] == "taskqp":
                fails += s["failures"]
                if s["method"] != "nullspace":  # the closed form does not take limits
                    viols += s["q_violations"] + s["v_violations"]
    rows.append(
        {"target": "zero taskqp solver failures (every run)", "value": fails, "met": fails == 0}
    )
    rows.append(
        {
            "target": "zero taskqp hard-limit violations (QP methods, every run)",
            "value": viols,
            "met": viols == 0,
        }
    )
    return rows


class _S:
    """Attribute view of a summary dict (for :func:`contest.best`)."""

    def __init__(self, d: dict) -> None:
        self.__dict__.update(d)


def targets_markdown(rows: list[dict]) -> str:
    out = ["| target | measured | met |", "|---|---:|:---:|"]
    for r in rows:
        v = r["value"]
        shown = "—" if v is None else (f"{v:.2f}" if isinstance(v, float) else str(v))
        out.append(f"| {r['target']} | {shown} | {'yes' if r['met'] else '**no**'} |")
    return "\n".join(out)


def headline_markdown(results: list[dict]) -> str:
    """One row per problem: Pink best vs taskqp's fastest clean run of each method."""
    out = [
        "| problem | nv | Pink best (µs) | weighted (µs, ×) | lexicographic (µs, ×) | "
        "closed form (µs) | numpy pinv (µs) |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for res in results:
        ss = [_S(s) for s in res["summaries"]]
        pink = contest.best(ss, "pink")

        def cell(method: str, family: str = "taskqp", ss=ss, pink=pink) -> str:
            s = contest.best(ss, family, method)
            if s is None:
                return "—"
            if pink is None or family != "taskqp" or method == "nullspace":
                return f"{s.median_us:.0f}"
            return f"{s.median_us:.0f} ({s.solver}, {s.median_us / pink.median_us:.2f}×)"

        pink_cell = f"{pink.median_us:.0f} ({pink.solver})" if pink else "—"
        out.append(
            f"| {res['problem']} | {res['nv']} | {pink_cell} | {cell('weighted')} | "
            f"{cell('lexicographic')} | {cell('nullspace')} | {cell('nullspace', 'numpy')} |"
        )
    return "\n".join(out)


def health_markdown(results: list[dict]) -> str:
    """Failures and limit violations per library and solver, summed over every problem."""
    totals: dict[str, list[int]] = {}
    for res in results:
        for s in res["summaries"]:
            if s["family"] == "numpy" or s["method"] == "nullspace":
                continue  # the closed forms take no limits
            row = totals.setdefault(s["label"], [0, 0, 0, 0])
            row[0] += s["steps"]
            row[1] += s["failures"]
            row[2] += s["q_violations"]
            row[3] += s["v_violations"]
    out = [
        "| contender | steps | solver failures | steps with q beyond a limit | "
        "steps with v beyond a limit |",
        "|---|---:|---:|---:|---:|",
    ]
    for label, (n, f, q, v) in totals.items():
        out.append(f"| {label} | {n} | {f} | {q} | {v} |")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--steps", type=int, default=None, help="timed steps per run (2000; --readme: 700)"
    )
    parser.add_argument("--warmup", type=int, default=200)
    parser.add_argument(
        "--rounds", type=int, default=None, help="interleaved runs per contender (3; --readme: 9)"
    )
    parser.add_argument("--split-steps", type=int, default=500)
    parser.add_argument("--check-every", type=int, default=10)
    parser.add_argument(
        "--check-steps", type=int, default=1000, help="steps of the cross-check pass"
    )
    parser.add_argument("--scaling-steps", type=int, default=1000)
    parser.add_argument("--scaling-rounds", type=int, default=2)
    parser.add_argument("--no-scaling", action="store_true")
    parser.add_argument(
        "--budget",
        type=float,
        default=harness.RUN_BUDGET_S,
        help="wall-clock seconds one run may take before it is stopped and counted as failed",
    )
    parser.add_argument("--problems", nargs="*", default=None, help="e.g. panda/circle talos/jump")
    parser.add_argument("--quick", action="store_true", help="Pink with daqp and quadprog only")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results")
    parser.add_argument(
        "--render",
        action="store_true",
        help="only re-render the markdown from OUT/results.json (with --readme: step_table.json)",
    )
    parser.add_argument(
        "--readme",
        action="store_true",
        help="only the step table (Talos and Panda: placo, Pink, mink, taskqp): write "
        "OUT/step_table.{json,md} and regenerate the README's table",
    )
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    if args.readme:
        # Shorter runs, more rounds: load from other jobs comes and goes within seconds,
        # and finer interleaving spreads it over every contender alike.
        harness.RUN_BUDGET_S = args.budget
        steps, rounds = args.steps or 700, args.rounds or 9
        step_table.main(steps, args.warmup, rounds, args.render, args.out)
        return
    args.steps, args.rounds = args.steps or 2000, args.rounds or 3
    if args.render:
        render(json.loads((args.out / "results.json").read_text()), args.out)
        return
    harness.RUN_BUDGET_S = args.budget
    # Import every formulation and backend now: the children of later runs must not pick
    # up a half-edited module if the source tree changes while the benchmark runs.
    harness.import_everything()
    start = time.time()
    info = machine()
    chosen = pb.comparison_problems()
    if args.problems:
        chosen = [p for p in chosen if p.name in args.problems]

    def log(msg: str) -> None:
        print(msg, file=sys.stderr, flush=True)

    # OSQP's C library prints "Polishing not needed" even with verbose off; keep stdout clean.
    with harness.c_stdout_to_devnull():
        results = [
            contest.compare(
                p,
                args.steps,
                args.warmup,
                args.rounds,
                args.split_steps,
                args.check_every,
                compare_pink.contenders(p, args.quick, log),
                args.check_steps,
                log=log,
            )
            for p in chosen
        ]
        scale = None
        if not args.no_scaling:
            scale = scaling.run(args.scaling_steps, args.warmup, args.scaling_rounds, args.out, log)
    goal = targets(results, scale)
    info["load_avg_end"] = os.getloadavg()
    info["wall_s"] = round(time.time() - start, 1)
    info["command"] = (
        f"python benchmarks/run_all.py --steps {args.steps} --rounds {args.rounds} --out {args.out}"
    )
    info["settings"] = {"steps": args.steps, "rounds": args.rounds, "warmup": args.warmup}
    data = {
        "machine": info,
        "targets": goal,
        "comparison": results,
        "scaling": {k: v for k, v in (scale or {}).items() if k != "markdown"},
    }
    (args.out / "results.json").write_text(json.dumps(data, indent=1, default=float))
    (args.out / "machine.json").write_text(json.dumps(info, indent=1))
    render(data, args.out)
    print((args.out / "results.md").read_text())
    print(f"\nwrote {args.out}/results.md, results.json ({info['wall_s']} s)")


def render(data: dict, out: Path) -> None:
    """Write ``results.md`` and ``summary.md`` from the numbers of ``results.json``."""
    info, results, scale = data["machine"], data["comparison"], data.get("scaling") or None
    goal = targets(results, scale) if scale is not None else data["targets"]
    st = info.get("settings", {})
    md = [
        "# taskqp benchmarks",
        "",
        f"Machine: {info['cpu']}, {info['nproc']} cores, load {info['load_avg'][0]:.2f} → "
        f"{info['load_avg_end'][0]:.2f}; Python {info['python']}, numpy {info['numpy']}, "
        f"pin {info['pin']}, pin-pink {info['pin-pink']}, daqp {info['daqp']}, "
        f"proxsuite {info['proxsuite']}, osqp {info['osqp']}, quadprog {info['quadprog']}, "
        f"placo {info.get('placo', '?')}, mink {info.get('mink', '?')}, "
        f"mujoco {info.get('mujoco', '?')}; "
        f"taskqp {info['taskqp_commit']}; {info['date_utc']}."
        + (" " + step_report.path_sentence(info["taskqp_path"]) if info.get("taskqp_path") else ""),
        "",
        f"Command: `{info.get('command', 'python benchmarks/run_all.py')}`; "
        f"{st.get('rounds', '?')} interleaved runs × {st.get('steps', '?')} steps (after "
        f"{st.get('warmup', '?')} warm-up steps) per contender; a step is solve + integrate.",
        "",
        "## Targets",
        "",
        targets_markdown(goal),
        "",
        "## Headline",
        "",
        headline_markdown(results),
        "",
        "## placo, Pink, mink and taskqp (µs per step)",
        "",
        report.libraries_markdown(results),
        "",
        "### Velocities of placo and mink against taskqp weighted",
        "",
        report.libraries_checks_markdown(results),
        "",
        "## Failures and limit violations (every timed step of every problem)",
        "",
        health_markdown(results),
        "",
        "## Side by side with Pink",
        "",
        report.comparison_markdown(results),
    ]
    if scale and scale.get("levels"):
        table = scaling.markdown(scale["levels"], scale["dof"], scale["fits"])
        md += ["## Scaling", "", table, "", "![scaling](scaling.png)", ""]
    (out / "results.md").write_text("\n".join(md) + "\n")
    # The short form the README quotes: machine, targets, headline.
    (out / "summary.md").write_text(
        "\n".join(
            [
                *md[2:3],
                "",
                "placo, Pink, mink and taskqp, µs per step (a step is solve + integrate; "
                "each library's fastest solver without failures or limit violations; "
                "× placo: taskqp's median over placo's):",
                "",
                report.libraries_markdown(results),
                "",
                targets_markdown(goal),
                "",
                headline_markdown(results),
                "",
                health_markdown(results),
                "",
            ]
        )
    )


if __name__ == "__main__":
    main()
