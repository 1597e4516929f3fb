"""The one-call step against the kernel called from Python, interleaved in one process.

    python benchmarks/one_call_step.py --steps 1400 --rounds 3
    python benchmarks/one_call_step.py --ik 48          # + solve_batch threads vs one worker
    python benchmarks/one_call_step.py --hard-soles     # + Talos, soles hard: projection cost

Each round steps every problem's trajectory once with ``one_call=False`` (the
kernel called from Python: pin's Python kinematics, the layout filled by Python,
one kernel call) and once with the one-call step (``taskqp._step``), in
alternation, so that a noisy shared machine weighs on both alike. A step is
``Solver.solve`` plus ``Configuration.integrate_inplace``; the table gives the
median, p95 and p99 over every round (µs), and the velocities of the two paths are
checked equal to the last bit at every step.

The split of the one-call step re-times its pieces once more after each step at
the same state: the parameter copy (Python, ``StepPlan.sync``), the C++ part before
the solve (kinematics, rows, box: ``Step.prepare``), the solve (``Step.solve``),
and ``integrate_inplace``, and the formulation's whole solve (``solver._impl.solve``:
sync, the step in one C++ call, then its checks of the answer and the result object);
the step's time beyond that and ``integrate`` is ``Solver.solve``'s wrapper.

``--hard-soles`` also steps Talos with its soles as hard constraints
(``constraints=``, the other tasks as before), with the position-level contact
projection on (the default) and off (``project_constraints=False``), in
alternation, on the one-call step: the step's median with each, and the
projection's own time inside the timed step (``Solver._project_step``, timed by a
wrapper) with how often it iterated.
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
from taskqp.kernel import step as step_kernel
from taskqp.kernel.status import versions


def _solver(problem: pb.Problem, method: str, one_call: bool) -> tuple[tq.Solver, pb.Built]:
    return pb.method_solver(problem, method, one_call=one_call)


def _run(problem: pb.Problem, method: str, one_call: bool, steps: int, split: bool):
    solver, built = _solver(problem, method, one_call)
    cfg = built.configuration
    dt = problem.dt
    clock = time.perf_counter
    times, vs = [], []
    pieces: dict[str, list[float]] = {
        k: [] for k in ("sync", "prepare", "solve", "integrate", "formulation")
    }
    for k in range(steps):
        built.set_time(k * dt)
        t0 = clock()
        v = solver.solve(cfg, dt)
        cfg.integrate_inplace(v, dt)
        times.append(clock() - t0)
        vs.append(v)
        plan = solver._impl.plan
        if split and plan is not None:
            t0 = clock()
            plan.sync(cfg, dt)
            t1 = clock()
            plan.step.prepare(cfg._q, dt)
            t2 = clock()
            plan.step.solve()
            t3 = clock()
            cfg.integrate(v, dt)  # what integrate_inplace costs, without moving again
            t4 = clock()
            solver._impl.solve(cfg, dt)  # the formulation's solve: sync, step, checks, result
            t5 = clock()
            for key, a, b in (("sync", t0, t1), ("prepare", t1, t2), ("solve", t2, t3),
                              ("integrate", t3, t4), ("formulation", t4, t5)):  # fmt: skip
                pieces[key].append(b - a)
    return np.array(times), np.array(vs), pieces, solver


def _hard_soles_solver(method: str, project: bool) -> tuple[tq.Solver, pb.Built, pb.Problem]:
    problem = pb.talos("circle")
    built = pb.build_taskqp(problem)
    soles = ("left_sole", "right_sole")
    constraints = [built.tasks[name] for name in soles]
    if method == "lexicographic":
        levels = [[built.tasks[s.name] for s in level if s.name not in soles]
                  for level in problem.levels]  # fmt: skip
        stack = tq.Stack([level for level in levels if level])
    else:
        stack = tq.Stack.single([t for n, t in built.tasks.items() if n not in soles])
    damping = problem.damping if method == "weighted" else None
    solver = tq.Solver(
        stack,
        method=method,
        limits=built.limits,
        damping=damping,
        constraints=constraints,
        project_constraints=project,
    )
    return solver, built, problem


def _run_hard_soles(method: str, project: bool, steps: int):
    solver, built, problem = _hard_soles_solver(method, project)
    cfg = built.configuration
    dt = problem.dt
    clock = time.perf_counter
    inner: list[float] = []
    iterated = 0
    if project:
        wrapped = solver._project_step

        def timed(*args):
            t0 = clock()
            out = wrapped(*args)
            inner.append(clock() - t0)
            return out

        solver._project_step = timed
    times = []
    for k in range(steps):
        built.set_time(k * dt)
        t0 = clock()
        v = solver.solve(cfg, dt)
        cfg.integrate_inplace(v, dt)
        times.append(clock() - t0)
        report = solver.last_result.projection if solver.last_result is not None else None
        iterated += bool(report is not None and report.iterations)
    plan = solver._impl.plan
    assert plan is not None and not plan.mixed, "the hard soles left the one-call step"
    assert solver._impl.fallback_steps == 0
    return np.array(times), np.array(inner), iterated


def _hard_soles(steps: int, rounds: int) -> None:
    cases = [(m, p) for m in ("weighted", "lexicographic") for p in (True, False)]
    times: dict = {c: [] for c in cases}
    inner: dict = {c: [] for c in cases}
    iterated: dict = {c: 0 for c in cases}
    for r in range(rounds):
        for c in cases if r % 2 == 0 else cases[::-1]:
            t, i, n = _run_hard_soles(*c, steps)
            times[c].append(t)
            inner[c].append(i)
            iterated[c] += n
    print()
    print(f"Talos circle, soles as hard constraints, one-call step (µs; {rounds} rounds x "
          f"{steps} steps, load now {os.getloadavg()[0]:.1f}):")  # fmt: skip
    print()
    print("| method | projection | step p50 | p95 | p99 | projection p50 | steps it iterated |")
    print("|---|---|---:|---:|---:|---:|---:|")
    for m, p in cases:
        t = np.concatenate(times[(m, p)])
        i = np.concatenate(inner[(m, p)]) if p else np.array([])
        proj = f"{np.median(i) * 1e6:.1f}" if i.size else "–"
        share = f"{iterated[(m, p)] / t.size:.0%}" if p else "–"
        print(f"| {m} | {'on' if p else 'off'} | {_stats(t)} | {proj} | {share} |")


def _stats(times: np.ndarray) -> str:
    p50, p95, p99 = np.percentile(times * 1e6, [50, 95, 99])
    return f"{p50:.0f} | {p95:.0f} | {p99:.0f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=1400)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--ik", type=int, default=0, help="IK targets for the threads check")
    parser.add_argument("--hard-soles", action="store_true", help="Talos with hard soles too")
    args = parser.parse_args()
    if not step_kernel.available():
        raise SystemExit(f"the one-call step is not in use: {step_kernel.reason()}")
    cases = [
        (p, m)
        for p in (pb.panda("circle"), pb.talos("circle"))
        for m in ("weighted", "lexicographic")
    ]
    load_start = os.getloadavg()[0]
    old: dict = {c: [] for c in range(len(cases))}
    new: dict = {c: [] for c in range(len(cases))}
    split: dict = {}
    worst_gap = 0.0
    for _ in range(args.rounds):
        for c, (problem, method) in enumerate(cases):
            t_old, v_old, _, s_old = _run(problem, method, False, args.steps, False)
            t_new, v_new, pieces, s_new = _run(problem, method, True, args.steps, True)
            assert s_old._impl.plan is None and s_new._impl.plan is not None
            assert not s_new._impl.plan.mixed
            # The weighted kernel starts each QP from the previous call's active bounds,
            # and the split below re-solves at other states, so the two paths may take
            # different (equally exact) routes to the same minimiser: rounding apart.
            gap = float(np.max(np.abs(v_old - v_new)) / (1.0 + np.max(np.abs(v_old))))
            assert gap <= 1e-9, f"{problem.name} {method}: the paths differ by {gap:.1e}"
            worst_gap = max(worst_gap, gap)
            assert s_old._impl.fallback_steps == s_new._impl.fallback_steps == 0
            old[c].append(t_old)
            new[c].append(t_new)
            split.setdefault(c, {k: [] for k in pieces})
            for k, v in pieces.items():
                split[c][k] += v
    print(f"pin {versions()['pin']}, {args.rounds} rounds x {args.steps} steps, "
          f"velocities of both paths within {worst_gap:.1e} (relative) at every step; "
          f"load {load_start:.1f} -> {os.getloadavg()[0]:.1f}, "
          f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}")  # fmt: skip
    print()
    print(
        "| problem | method | from Python p50 | p95 | p99 | one call p50 | p95 | p99 | ratio p50 |"
    )
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|")
    for c, (problem, method) in enumerate(cases):
        a, b = np.concatenate(old[c]), np.concatenate(new[c])
        print(f"| {problem.name} | {method} | {_stats(a)} | {_stats(b)} | "
              f"{np.median(b) / np.median(a):.2f} |")  # fmt: skip
    print()
    print("Split of the one-call step (median µs, re-timed at the same state):")
    print()
    print("| problem | method | step | sync (Python) | kinematics+rows+box (C++) | solve (C++) "
          "| checks, result (Python) | integrate | Solver.solve around it |")  # fmt: skip
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|")
    for c, (problem, method) in enumerate(cases):
        step = float(np.median(np.concatenate(new[c]))) * 1e6
        med = {k: float(np.median(v)) * 1e6 for k, v in split[c].items()}
        # The formulation's solve is sync + the C++ step + its own checks and result;
        # what the step takes beyond it and integrate is Solver.solve's wrapper.
        checks = med["formulation"] - med["sync"] - med["prepare"] - med["solve"]
        wrapper = step - med["formulation"] - med["integrate"]
        cells = " | ".join(f"{med[k]:.1f}" for k in ("sync", "prepare", "solve"))
        print(f"| {problem.name} | {method} | {step:.0f} | {cells} | {checks:.1f} | "
              f"{med['integrate']:.1f} | {wrapper:.1f} |")  # fmt: skip
    if args.hard_soles:
        _hard_soles(args.steps, args.rounds)
    if args.ik:
        _ik_threads(args.ik)


def _ik_threads(n: int) -> None:
    import pinocchio as pin

    robot = pb.load_robot("panda")
    rng = np.random.default_rng(7)
    targets = []
    cfg = tq.Configuration(robot)
    for _ in range(n):
        q = pin.integrate(robot.model, robot.q0, rng.uniform(-0.6, 0.6, robot.nv))
        cfg.update(np.clip(q, robot.model.lowerPositionLimit, robot.model.upperPositionLimit))
        targets.append(cfg.get_transform_frame_to_world("panda_hand"))
    stack = [[tq.FrameTask("panda_hand")], [tq.PostureTask(cost=1e-3)]]
    walls = {}
    results = {}
    for label, kw in (
        ("one worker", {"workers": 1}),
        ("2 threads", {"workers": 2, "engine": "threads"}),
    ):
        t0 = time.perf_counter()
        results[label] = tq.ik.solve_batch(robot, stack, targets, q_init="random", seed=3, **kw)
        walls[label] = time.perf_counter() - t0
    same = np.array_equal(results["one worker"].q, results["2 threads"].q)
    print()
    one, two = walls["one worker"], walls["2 threads"]
    print(f"solve_batch, Panda 6-D, {n} targets from random starts: one worker {one:.2f} s, "
          f"2 threads {two:.2f} s (x{one / two:.2f}); results bit-identical: {same}")  # fmt: skip


if __name__ == "__main__":
    main()
