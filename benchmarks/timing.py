"""Timed runs: one ``perf_counter_ns`` pair per step, limits and tracking checked untimed.

Every runner steps one library through a :class:`~problems.Problem` from its
initial posture: set the targets for time ``t`` (untimed), then solve and
integrate (timed). After each step the run checks, untimed, that ``q`` and ``v``
respect the hard limits and measures the tracking error of the moving target.
Each run can go to a child process with a wall-clock budget (:func:`isolated`):
a backend that hangs in C code cannot be interrupted any other way.
"""

from __future__ import annotations

import gc
import time
from collections.abc import Callable

import numpy as np
import pinocchio as pin
from problems import Problem, load_robot
from runners import Runner
from summary import RunRecord, Summary, summarise

# Limits are checked with the same tolerance as Pink's own check (rad or m).
Q_TOL = 1e-6
V_RTOL = 1e-6


class LimitChecker:
    """Finite position and velocity limits of a model, checked against q and v."""

    def __init__(self, model: pin.Model, check_velocity: bool) -> None:
        lo, hi = model.lowerPositionLimit, model.upperPositionLimit
        self.q_idx = np.flatnonzero((hi < 1e20) & (hi > lo + 1e-10))
        self.q_lo, self.q_hi = lo[self.q_idx], hi[self.q_idx]
        vmax = model.velocityLimit
        self.v_idx = np.flatnonzero((vmax < 1e20) & (vmax > 1e-10)) if check_velocity else []
        self.v_max = vmax[self.v_idx]

    def q_excess(self, q: np.ndarray) -> float:
        qi = q[self.q_idx]
        return float(
            max(0.0, np.max(self.q_lo - qi, initial=0.0), np.max(qi - self.q_hi, initial=0.0))
        )

    def v_excess(self, v: np.ndarray) -> float:
        if len(self.v_idx) == 0:
            return 0.0
        return float(max(0.0, np.max(np.abs(v[self.v_idx]) - self.v_max * (1 + V_RTOL))))


class Tracker:
    """Position error (m) of the moving task's frame (or CoM) against its current target."""

    def __init__(self, problem: Problem) -> None:
        self.model = load_robot(problem.robot).model
        self.data = self.model.createData()
        spec = next(s for s in problem.tasks if s.name == problem.moving)
        self.frame_id = self.model.getFrameId(spec.frame) if spec.kind == "frame" else None

    def error(self, q: np.ndarray, target: object) -> float:
        if self.frame_id is not None:
            pin.framesForwardKinematics(self.model, self.data, q)
            return float(
                np.linalg.norm(self.data.oMf[self.frame_id].translation - target.translation)
            )
        com = pin.centerOfMass(self.model, self.data, q)
        return float(np.linalg.norm(com - target))


def timed_run(runner: Runner, steps: int, warmup: int, progress=None) -> RunRecord:
    """Reset, warm up, then time ``steps`` steps of solve + integrate.

    ``progress``: optional shared counter set to the number of steps done (for
    a parent process that may have to stop a run that hangs).
    """
    problem = runner.problem
    runner.reset()
    checker = LimitChecker(load_robot(problem.robot).model, problem.velocity_limit)
    tracker = Tracker(problem)
    times = np.empty(steps)
    cpu = np.empty(steps)
    rec = RunRecord(runner.label, times, cpu_us=cpu)
    errs = np.empty(steps)
    clock = time.perf_counter_ns
    # This thread's CPU time, read outside the wall-clock pair: a step preempted by
    # another job on a shared machine is long on the wall clock, not on this one.
    cpu_clock = time.thread_time_ns
    gc.collect()
    for k in range(warmup + steps):
        runner.set_time(k * problem.dt)
        c0 = cpu_clock()
        t0 = clock()
        try:
            v = runner.solve()
            if not np.all(np.isfinite(v)):
                raise FloatingPointError("non-finite velocity")
            runner.integrate(v)
        except Exception as exc:  # counted, never hidden: every failure is reported
            v = None  # nothing commanded: no velocity to check
            if k >= warmup:
                rec.failures += 1
                if len(rec.failure_messages) < 3:
                    rec.failure_messages.append(f"step {k}: {type(exc).__name__}: {exc}"[:300])
        t1 = clock()
        c1 = cpu_clock()
        if progress is not None:
            progress.value = k + 1
        if k < warmup:
            continue
        i = k - warmup
        times[i] = (t1 - t0) * 1e-3
        cpu[i] = (c1 - c0) * 1e-3
        q = runner.q
        dq = checker.q_excess(q)
        dv = 0.0 if v is None else checker.v_excess(runner.pin_velocity(v))
        if dq > Q_TOL:
            rec.q_violations += 1
        if dv > 0.0:
            rec.v_violations += 1
        rec.max_q_violation = max(rec.max_q_violation, dq)
        rec.max_v_violation = max(rec.max_v_violation, dv)
        errs[i] = tracker.error(q, runner.tracking_target())
    rec.track_err_mean_mm = float(np.mean(errs) * 1e3)
    rec.track_err_max_mm = float(np.max(errs) * 1e3)
    rec.steps_done = steps
    return rec


#: Wall-clock budget (s) of one run in a child process; a backend that hangs
#: in C code cannot be interrupted any other way.
RUN_BUDGET_S = 150.0


def isolated(fn: Callable, budget_s: float, *args, **kwargs) -> tuple[str, object, int]:
    """Run ``fn(*args, progress=counter, **kwargs)`` in a forked child with a time budget.

    Returns ``(status, value, steps_done)`` with status ``"ok"``, ``"error"``
    (value: the message) or ``"timeout"`` (the child was killed).
    """
    import multiprocessing as mp

    ctx = mp.get_context("fork")
    counter = ctx.Value("i", 0, lock=False)
    recv, send = ctx.Pipe(duplex=False)

    def child() -> None:
        try:
            send.send(("ok", fn(*args, progress=counter, **kwargs)))
        except BaseException as exc:  # reported to the parent, never swallowed
            send.send(("error", f"{type(exc).__name__}: {exc}"[:300]))
        finally:
            send.close()

    proc = ctx.Process(target=child, daemon=True)
    proc.start()
    send.close()
    status, value = "timeout", None
    if recv.poll(budget_s):
        try:
            status, value = recv.recv()
        except EOFError:
            status, value = "error", f"child exited with code {proc.exitcode}"
    proc.join(timeout=2.0)
    if proc.is_alive():
        proc.kill()
        proc.join()
    recv.close()
    return status, value, int(counter.value)


def guarded_run(runner: Runner, steps: int, warmup: int, budget_s: float) -> RunRecord:
    """:func:`timed_run` in a child process; a run past ``budget_s`` is recorded as timed out."""
    status, value, done = isolated(timed_run, budget_s, runner, steps, warmup)
    if status == "ok":
        return value
    rec = RunRecord(runner.label, np.empty(0), timed_out=status == "timeout", steps_done=done)
    rec.failures = 1
    what = f"no answer within {budget_s:.0f} s" if rec.timed_out else str(value)
    rec.failure_messages = [f"run stopped at step {done} of {warmup + steps}: {what}"]
    return rec


def alternate(
    runners: list[Runner],
    steps: int,
    warmup: int,
    rounds: int,
    log: Callable[[str], None] = print,
    budget_s: float | None = None,
) -> list[Summary]:
    """Run every runner ``rounds`` times, interleaved, reversing the order each round.

    Each run is a child process with a wall-clock budget; a contender that
    times out once is not run again (it would only stall the others).
    """
    budget_s = RUN_BUDGET_S if budget_s is None else budget_s
    records: dict[int, list[RunRecord]] = {i: [] for i in range(len(runners))}
    order = list(range(len(runners)))
    for r in range(rounds):
        seq = order if r % 2 == 0 else order[::-1]
        for i in seq:
            if any(rec.timed_out for rec in records[i]):
                continue
            rec = guarded_run(runners[i], steps, warmup, budget_s)
            records[i].append(rec)
            label = f"    round {r + 1}/{rounds} {runners[i].label:<34}"
            if not rec.times_us.size:
                log(f"{label} STOPPED: {rec.failure_messages[0]}")
                continue
            med = np.median(rec.times_us)
            fail = f"  FAIL {rec.failures}" if rec.failures else ""
            log(f"{label} median {med:8.1f} µs{fail}")
    return [summarise(runners[i], records[i]) for i in range(len(runners))]
