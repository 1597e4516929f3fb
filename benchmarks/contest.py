"""Timing, splitting and cross-checking contenders on one problem, and a two-library CLI.

:mod:`compare_pink` (every library), :mod:`compare_mink` and :mod:`compare_placo`
(one library against taskqp) all run their contenders through :func:`compare`;
it sits below the three so that none of them imports another for it.
"""

from __future__ import annotations

import argparse

import harness
import problems as pb


def best(
    summaries: list[harness.Summary], family: str, method: str | None = None, clean: bool = True
) -> harness.Summary | None:
    """Fastest contender of a family (and method); ``clean``: without failures or violations."""
    pool = [
        s
        for s in summaries
        if s.family == family
        and (method is None or s.method == method)
        and s.median_us == s.median_us  # not NaN: the run produced timings
    ]
    if clean:
        pool = [
            s for s in pool if s.failures == 0 and s.q_violations == 0 and s.v_violations == 0
        ] or pool
    return min(pool, key=lambda s: s.median_us) if pool else None


def compare(
    problem: pb.Problem,
    steps: int,
    warmup: int,
    rounds: int,
    split_steps: int,
    check_every: int,
    runners: list[harness.Runner],
    check_steps: int = 1000,
    log=print,
) -> dict:
    """Time, split and cross-check every runner on ``problem``; return a JSON-able dict."""
    log(f"== {problem.name}")
    summaries = harness.alternate(runners, steps, warmup, rounds, log)
    budget = harness.RUN_BUDGET_S
    stalled = {s.label for s in summaries if s.timeouts}
    for runner, summary in zip(runners, summaries, strict=True):
        if summary.label in stalled:
            continue
        status, value, _ = harness.isolated(
            harness.measure_split, budget, runner, split_steps, warmup
        )
        summary.split_us = value if status == "ok" else {}
    checks = []
    backends = harness.taskqp_solvers()
    for runner in runners:
        if runner.label in stalled:
            continue
        if isinstance(runner, harness.TaskqpRunner) and runner.method in (
            "weighted",
            "lexicographic",
        ):
            # Compare with another exact (active-set) backend than the one under test.
            reference = next(
                (b for b in ("daqp", "quadprog") if b in backends and b != runner.solver), None
            )
            status, value, done = harness.isolated(
                harness.cross_check,
                budget,
                problem,
                harness.TaskqpRunner(problem, runner.method, runner.solver or None),
                min(steps, check_steps),
                check_every,
                reference,
            )
        elif hasattr(runner, "reference_problem"):
            # placo / mink against taskqp weighted at their own states.
            reference = next((b for b in ("daqp", "quadprog") if b in backends), None)
            status, value, done = harness.isolated(
                harness.cross_check_other,
                budget,
                runner,
                min(steps, check_steps),
                check_every,
                reference,
            )
        else:
            continue
        if status == "ok":
            checks += [c.as_dict() for c in value]
        else:
            log(f"    cross-check of {runner.label} stopped at step {done}: {status} {value}")
    pink_best = best(summaries, "pink")
    ratios = {}
    for s in summaries:
        if pink_best is not None:
            ratios[s.label] = s.median_us / pink_best.median_us
    # placo with every task weighted, as taskqp weighted and Pink (not the hard-soles variant).
    placo = best(summaries, "placo", "weighted")
    ratios_placo = {}
    for s in summaries:
        if placo is not None:
            ratios_placo[s.label] = s.median_us / placo.median_us
    numpy_step = best(summaries, "numpy")
    closed = next((s for s in summaries if s.method == "nullspace" and s.family == "taskqp"), None)
    return {
        "problem": problem.name,
        "robot": problem.robot,
        "nv": int(pb.load_robot(problem.robot).model.nv),
        "dt": problem.dt,
        "trajectory": problem.trajectory,
        "levels": [[t.name for t in lv] for lv in problem.levels],
        "steps_per_run": steps,
        "rounds": rounds,
        "summaries": [s.as_dict() for s in summaries],
        "pink_best": pink_best.label if pink_best else None,
        "ratios_to_pink_best": ratios,
        "placo": placo.label if placo else None,
        "ratios_to_placo": ratios_placo,
        "closed_form_vs_numpy": (closed.median_us / numpy_step.median_us)
        if closed and numpy_step
        else None,
        "cross_checks": checks,
    }


def against_taskqp(
    library: str, doc: str, available, runners, argv: list[str] | None = None
) -> None:
    """One other library against taskqp weighted on each problem (compare_placo/_mink's CLI)."""
    from report import comparison_markdown

    parser = argparse.ArgumentParser(description=doc.splitlines()[0])
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--warmup", type=int, default=200)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--check-every", type=int, default=10)
    parser.add_argument("--problems", nargs="*", default=None)
    args = parser.parse_args(argv)
    ok, why = available()
    if not ok:
        print(f"{library} is not importable ({why}): nothing to compare")
        return
    chosen = pb.comparison_problems()
    if args.problems:
        chosen = [p for p in chosen if p.name in args.problems]
    results = []
    for p in chosen:
        backend = (harness.taskqp_solvers() or [None])[0]
        others = [*runners(p), harness.TaskqpRunner(p, "weighted", backend)]
        results.append(
            compare(
                p,
                args.steps,
                args.warmup,
                args.rounds,
                split_steps=200,
                check_every=args.check_every,
                runners=others,
                check_steps=args.steps,
            )
        )
    print(comparison_markdown(results))
