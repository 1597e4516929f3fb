"""Timing harness: runners for Pink and taskqp, timed loops, checks and cross-checks.

placo's and mink's runners (``compare_placo.py``, ``compare_mink.py``) plug into
the same loops: they keep their own joint layout and convert, untimed, through
:meth:`Runner.q` and :meth:`Runner.pin_velocity`; :func:`cross_check_other`
compares them with taskqp weighted.

Every runner steps one library through a :class:`~problems.Problem` from its
initial posture: set the targets for time ``t`` (untimed), then solve and
integrate (timed, one ``perf_counter_ns`` pair per step). After each step the
harness checks, untimed, that ``q`` and ``v`` respect the hard limits and
measures the tracking error of the moving target.

Cross-checks run in a separate untimed pass (:func:`cross_check`), so the
extra solves never disturb the timed runs' caches.
"""

from __future__ import annotations

import contextlib
import functools
import gc
import logging
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from problems import Built, Problem, build_pink, build_taskqp, load_robot, taskqp_stack

import taskqp as tq

# Limits are checked with the same tolerance as Pink's own check (rad or m).
Q_TOL = 1e-6
V_RTOL = 1e-6
PINK_SOLVERS_PREFERRED = ("daqp", "quadprog", "proxqp", "osqp")

logging.getLogger().setLevel(logging.ERROR)  # Pink logs a warning per out-of-limit joint


@contextlib.contextmanager
def c_stdout_to_devnull():
    """Silence what C libraries write to file descriptor 1 (Python's own prints too)."""
    sys.stdout.flush()
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(devnull)
        os.close(saved)


# -------------------------------------------------------------------- runners
class Runner:
    """One library + method + solver on one problem. Subclasses fill ``reset`` and ``solve``."""

    label: str = ""
    family: str = ""  # "pink", "taskqp", "numpy", "placo", "mink"
    method: str = ""
    solver: str = ""

    def __init__(self, problem: Problem) -> None:
        self.problem = problem
        self.built: Built | None = None

    def reset(self) -> None:
        """Back to q0 with the targets of t = 0 and a fresh solver (no warm start)."""
        raise NotImplementedError

    def solve(self) -> np.ndarray:
        """Velocity at the current configuration (nv)."""
        raise NotImplementedError

    def integrate(self, v: np.ndarray) -> None:
        self.built.configuration.integrate_inplace(v, self.problem.dt)

    def set_time(self, t: float) -> None:
        self.built.set_time(t)

    @property
    def q(self) -> np.ndarray:
        """Configuration in the Pinocchio layout of :func:`problems.load_robot` (untimed)."""
        return np.array(self.built.configuration.q)

    def pin_velocity(self, v: np.ndarray, q: np.ndarray | None = None) -> np.ndarray:
        """``v`` as returned by :meth:`solve`, in the Pinocchio layout (untimed, for checks).

        ``q``: the configuration (Pinocchio layout) ``v`` was computed at, for
        layouts whose conversion depends on it; default: the current one.
        """
        return v

    def tracking_target(self) -> object:
        """Current target of the moving task (``pin.SE3`` or CoM position)."""
        return _current_target(self)


class PinkRunner(Runner):
    family = "pink"
    method = "weighted"

    def __init__(self, problem: Problem, solver: str) -> None:
        super().__init__(problem)
        self.solver = solver
        self.label = f"pink {solver}"

    def reset(self) -> None:
        self.built = build_pink(self.problem)
        self._tasks = list(self.built.tasks.values())

    def solve(self) -> np.ndarray:
        from pink import solve_ik

        return solve_ik(
            self.built.configuration,
            self._tasks,
            self.problem.dt,
            solver=self.solver,
            damping=self.problem.damping,
            limits=self.built.limits,
            safety_break=False,
        )


class TaskqpRunner(Runner):
    family = "taskqp"

    def __init__(self, problem: Problem, method: str, solver: str | None = None) -> None:
        super().__init__(problem)
        self.method = method
        self.solver = solver or ""
        self.label = f"taskqp {method}" + (f" {solver}" if solver else "")

    def make_solver(self, built: Built) -> tq.Solver:
        stack = taskqp_stack(self.problem, built)
        if self.method.startswith("nullspace"):
            return tq.Solver(stack, method=self.method)
        kwargs = {}
        if self.method == "weighted":
            kwargs["damping"] = self.problem.damping
        return tq.Solver(
            stack, method=self.method, solver=self.solver or None, limits=built.limits, **kwargs
        )

    def reset(self) -> None:
        self.built = build_taskqp(self.problem)
        self.engine = self.make_solver(self.built)

    def solve(self) -> np.ndarray:
        return self.engine.solve(self.built.configuration, self.problem.dt)


class NumpyPinvRunner(Runner):
    """The bare-numpy baseline of the closed form: the same rows, ``np.linalg.pinv`` per level.

    What a user would write by hand: stack each level's weighted rows, one
    ``pinv`` per level reused for the increment and the projector.
    """

    family = "numpy"
    method = "nullspace"
    solver = "np.linalg.pinv"
    label = "numpy pinv"
    rcond = 1e-6  # relative cut-off; the problems' singular values are far from it

    def reset(self) -> None:
        self.built = build_taskqp(self.problem)
        self._levels = [[self.built.tasks[s.name] for s in lv] for lv in self.problem.levels]

    def solve(self) -> np.ndarray:
        cfg, dt = self.built.configuration, self.problem.dt
        nv = cfg.nv
        v = np.zeros(nv)
        N = np.eye(nv)
        for level in self._levels:
            rows = [t.compute_rows(cfg, dt) for t in level]
            A = np.vstack([r.A * r.cost[:, None] for r in rows])
            b = np.concatenate([r.b * r.cost for r in rows])
            M = A @ N
            P = np.linalg.pinv(M, rcond=self.rcond)
            v = v + P @ (b - A @ v)
            N = N - P @ M
        return v


# ---------------------------------------------------------------- run records
@dataclass
class RunRecord:
    """What one timed run measured (times in µs)."""

    label: str
    times_us: np.ndarray
    failures: int = 0
    failure_messages: list[str] = field(default_factory=list)
    q_violations: int = 0  # steps with a joint beyond its position limit (> Q_TOL)
    v_violations: int = 0  # steps with a joint velocity beyond its limit
    max_q_violation: float = 0.0
    max_v_violation: float = 0.0
    track_err_mean_mm: float = 0.0
    track_err_max_mm: float = 0.0
    timed_out: bool = False  # killed after the wall-clock budget (see isolated)
    steps_done: int = 0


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


def _current_target(runner: Runner) -> object:
    task = runner.built.tasks[runner.problem.moving]
    for attr in ("target", "transform_target_to_world", "target_com"):
        value = getattr(task, attr, None)
        if value is not None:
            return value
    raise AttributeError(f"no target on {task!r}")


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
    rec = RunRecord(runner.label, times)
    errs = np.empty(steps)
    clock = time.perf_counter_ns
    gc.collect()
    for k in range(warmup + steps):
        runner.set_time(k * problem.dt)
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
        if progress is not None:
            progress.value = k + 1
        if k < warmup:
            continue
        i = k - warmup
        times[i] = (t1 - t0) * 1e-3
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


# --------------------------------------------------------------- statistics
@dataclass
class Summary:
    """Pooled statistics of one contender over every round."""

    label: str
    family: str
    method: str
    solver: str
    median_us: float
    p95_us: float
    p99_us: float
    round_medians_us: list[float]
    steps: int
    failures: int
    q_violations: int
    v_violations: int
    max_q_violation: float
    max_v_violation: float
    track_err_mean_mm: float
    track_err_max_mm: float
    failure_messages: list[str]
    timeouts: int = 0
    split_us: dict[str, float] = field(default_factory=dict)

    def as_dict(self) -> dict:
        return dict(self.__dict__)


def summarise(runner: Runner, records: list[RunRecord]) -> Summary:
    done = [r for r in records if r.times_us.size]
    pooled = np.concatenate([r.times_us for r in done]) if done else np.empty(0)
    nan = float("nan")
    return Summary(
        label=runner.label,
        family=runner.family,
        method=runner.method,
        solver=runner.solver,
        median_us=float(np.median(pooled)) if pooled.size else nan,
        p95_us=float(np.percentile(pooled, 95)) if pooled.size else nan,
        p99_us=float(np.percentile(pooled, 99)) if pooled.size else nan,
        round_medians_us=[float(np.median(r.times_us)) for r in done],
        steps=int(pooled.size),
        failures=sum(r.failures for r in records),
        q_violations=sum(r.q_violations for r in records),
        v_violations=sum(r.v_violations for r in records),
        max_q_violation=max(r.max_q_violation for r in records),
        max_v_violation=max(r.max_v_violation for r in records),
        track_err_mean_mm=float(np.mean([r.track_err_mean_mm for r in done])) if done else nan,
        track_err_max_mm=max((r.track_err_max_mm for r in done), default=nan),
        failure_messages=next((r.failure_messages for r in records if r.failure_messages), []),
        timeouts=sum(r.timed_out for r in records),
    )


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


# -------------------------------------------------------------------- split
class _Buckets:
    """Accumulates wall time per bucket from wrapped callables."""

    def __init__(self) -> None:
        self.ns: dict[str, int] = {}
        self.depth = 0

    def wrap(self, bucket: str, fn: Callable) -> Callable:
        clock = time.perf_counter_ns

        # wraps: signature inspection (e.g. taskqp's check for a backend's `trusted`
        # fast path) must see the wrapped function, or the instrumented run takes
        # a slower path than the timed one.
        @functools.wraps(fn)
        def timed(*args, **kwargs):
            # Only the outermost instrumented call counts, so buckets never double count.
            if self.depth:
                return fn(*args, **kwargs)
            self.depth += 1
            t0 = clock()
            try:
                return fn(*args, **kwargs)
            finally:
                self.ns[bucket] = self.ns.get(bucket, 0) + clock() - t0
                self.depth -= 1

        return timed


def _instrument_pink(runner: PinkRunner, buckets: _Buckets) -> Callable[[], None]:
    cfg = runner.built.configuration
    cfg.update = buckets.wrap("kinematics", cfg.update)
    cfg.check_limits = buckets.wrap("limits", cfg.check_limits)
    for task in runner.built.tasks.values():
        task.compute_qp_objective = buckets.wrap("task rows", task.compute_qp_objective)
    for lim in runner.built.limits:
        lim.compute_qp_inequalities = buckets.wrap("limits", lim.compute_qp_inequalities)
    return shim_qpsolvers("pink.solve_ik", buckets)


def shim_qpsolvers(module_name: str, buckets: _Buckets) -> Callable[[], None]:
    """Time ``qpsolvers.solve_problem`` as seen by ``module_name`` (Pink's, mink's solve_ik).

    Returns the function that puts the module's own ``qpsolvers`` back.
    """
    import qpsolvers

    module = sys.modules[module_name]
    original = module.qpsolvers

    class _Shim:
        Problem = qpsolvers.Problem
        solve_problem = staticmethod(buckets.wrap("solver", qpsolvers.solve_problem))

    module.qpsolvers = _Shim

    def undo() -> None:
        module.qpsolvers = original

    return undo


def _backends_of(obj: object, seen: set[int] | None = None, depth: int = 0) -> list[object]:
    """Backend objects reachable from a formulation (attributes, lists, dicts; 3 levels)."""
    from taskqp.backends.backend import Backend

    seen = seen if seen is not None else set()
    if id(obj) in seen or depth > 3:
        return []
    seen.add(id(obj))
    if isinstance(obj, Backend):
        return [obj]
    found = []
    children: list = []
    if isinstance(obj, dict):
        children = list(obj.values())
    elif isinstance(obj, (list, tuple)):
        children = list(obj)
    elif hasattr(obj, "__dict__") and type(obj).__module__.startswith("taskqp"):
        children = list(vars(obj).values())
    for child in children:
        found += _backends_of(child, seen, depth + 1)
    return found


def _instrument_taskqp(
    runner: TaskqpRunner | NumpyPinvRunner, buckets: _Buckets
) -> Callable[[], None]:
    cfg = runner.built.configuration
    cfg.update = buckets.wrap("kinematics", cfg.update)
    for task in runner.built.tasks.values():
        for name in (
            "compute_rows",
            "compute_rows_unchecked",
            "compute_error",
            "compute_jacobian",
            "compute_bounds",
        ):
            if hasattr(task, name):
                setattr(task, name, buckets.wrap("task rows", getattr(task, name)))
    for lim in runner.built.limits:
        lim.compute_bounds = buckets.wrap("limits", lim.compute_bounds)
    engine = getattr(runner, "engine", None)
    impl = getattr(engine, "_impl", None)
    for backend in _backends_of(impl) if impl is not None else []:
        for name in ("solve", "solve_hierarchy"):
            if hasattr(backend, name):
                setattr(backend, name, buckets.wrap("solver", getattr(backend, name)))
    return lambda: None


def measure_split(runner: Runner, steps: int, warmup: int, progress=None) -> dict[str, float]:
    """Median-free split: mean µs per step in each bucket over an instrumented run.

    The wrappers add ~0.2 µs per wrapped call; ``overhead`` is everything the
    buckets do not cover (formulation glue, stacking, validation, integrate).
    """
    problem = runner.problem
    runner.reset()
    buckets = _Buckets()
    keys: tuple[str, ...] = ("kinematics", "task rows", "limits", "solver")
    if hasattr(runner, "instrument"):  # other libraries (placo, mink) say what they can split
        undo = runner.instrument(buckets)
        keys = runner.split_keys
    elif isinstance(runner, PinkRunner):
        undo = _instrument_pink(runner, buckets)
    else:
        undo = _instrument_taskqp(runner, buckets)
    clock = time.perf_counter_ns
    total = 0
    try:
        for k in range(warmup + steps):
            if k == warmup:
                buckets.ns.clear()
                total = 0
            runner.set_time(k * problem.dt)
            t0 = clock()
            try:
                v = runner.solve()
                runner.integrate(v)
            except Exception:
                pass
            total += clock() - t0
            if progress is not None:
                progress.value = k + 1
    finally:
        undo()
    out = {k: 0.0 for k in keys}  # 0: never called; a key left out cannot be split
    out.update({k: v * 1e-3 / steps for k, v in buckets.ns.items()})
    out["overhead"] = total * 1e-3 / steps - sum(out.values())
    out["total"] = total * 1e-3 / steps
    return out


# --------------------------------------------------------------- cross-check
@dataclass
class CrossCheck:
    """Agreement of one taskqp contender with independent references (rad/s)."""

    label: str
    reference: str
    checked_steps: int = 0
    inactive_steps: int = 0
    max_diff_inactive: float = 0.0
    max_diff_all: float = 0.0

    def as_dict(self) -> dict:
        return dict(self.__dict__)


class _PinkQP:
    """Pink's QP at an arbitrary q (its own configuration), for references."""

    def __init__(self, problem: Problem) -> None:
        import pink

        self.problem = problem
        self.built = build_pink(problem)
        self.model = self.built.configuration.model
        self.cfg = pink.Configuration(
            self.model, self.model.createData(), load_robot(problem.robot).q0
        )

    def qp(self, q: np.ndarray, targets: dict[str, object]):
        from pink import build_ik

        self.cfg.update(q)
        for name, task in self.built.tasks.items():
            task.set_target(targets[name])
        return build_ik(
            self.cfg,
            list(self.built.tasks.values()),
            self.problem.dt,
            damping=self.problem.damping,
            limits=self.built.limits,
        )

    def closed_form(self, problem_qp) -> np.ndarray:
        """Unconstrained minimiser ``−H⁻¹c / dt`` (the weighted least-squares velocity)."""
        return -np.linalg.solve(problem_qp.P, problem_qp.q) / self.problem.dt

    def solve(self, problem_qp, solver: str) -> np.ndarray | None:
        import qpsolvers

        x = qpsolvers.solve_problem(problem_qp, solver=solver).x
        return None if x is None else x / self.problem.dt

    def inactive(self, problem_qp, v: np.ndarray, tol: float = 1e-10) -> bool:
        """True if the reference ``v`` already satisfies every limit row (tol in Δq units).

        The reference is the unconstrained optimum (weighted least squares, or
        the closed-form recursion level by level); if it is feasible it is also
        the constrained optimum, so the QP's answer must equal it. (A joint
        resting exactly on its limit, like Talos's grippers, keeps a row tight
        at every step; tightness alone does not change the optimum.)
        """
        if problem_qp.G is None:
            return True
        return bool(np.all(problem_qp.G @ (v * self.problem.dt) <= problem_qp.h + tol))


def _targets_of(built: Built) -> dict[str, object]:
    out = {}
    for name, task in built.tasks.items():
        out[name] = task.target.copy() if hasattr(task.target, "copy") else task.target
    return out


def cross_check(
    problem: Problem,
    runner: TaskqpRunner,
    steps: int,
    every: int,
    reference_backend: str | None,
    progress=None,
) -> list[CrossCheck]:
    """Step ``runner`` through the trajectory and compare its ``v`` with references.

    References, all evaluated at the runner's own configuration:
    - weighted: the unconstrained weighted least squares from Pink's Hessian
      (only where no limit is active), and Pink's QP solved by quadprog (always);
    - lexicographic: taskqp's closed-form recursion (``nullspace``, only where no
      limit is active);
    - both: the same method on ``reference_backend`` (always).
    """
    runner.reset()
    pink_qp = _PinkQP(problem)
    closed = tq.Solver(taskqp_stack(problem, runner.built), method="nullspace")
    other = None
    if (
        reference_backend
        and reference_backend != runner.solver
        and runner.method in ("weighted", "lexicographic")
    ):
        other_runner = TaskqpRunner(problem, runner.method, reference_backend)
        other = other_runner.make_solver(runner.built)
    checks = {
        "closed form": CrossCheck(runner.label, "closed form (WLS / recursion)"),
        "pink quadprog": CrossCheck(runner.label, "Pink + quadprog, same QP"),
        "backend": CrossCheck(runner.label, f"taskqp {runner.method} {reference_backend}"),
    }
    dt = problem.dt

    for k in range(steps):
        if progress is not None:
            progress.value = k
        runner.set_time(k * dt)
        try:
            v = runner.solve()
        except Exception:
            continue
        if k % every == 0:
            cfg = runner.built.configuration
            q = cfg.q
            qp = pink_qp.qp(q, _targets_of(runner.built))
            if runner.method == "weighted":
                ref = pink_qp.closed_form(qp)
                _record(
                    checks["closed form"], float(np.max(np.abs(v - ref))), pink_qp.inactive(qp, ref)
                )
                ref_qp = pink_qp.solve(qp, "quadprog")
                if ref_qp is not None:
                    _record(
                        checks["pink quadprog"],
                        float(np.max(np.abs(v - ref_qp))),
                        pink_qp.inactive(qp, ref_qp),
                    )
            else:
                ref = closed.solve(cfg, dt)
                _record(
                    checks["closed form"], float(np.max(np.abs(v - ref))), pink_qp.inactive(qp, ref)
                )
            if other is not None:
                try:
                    ref_b = other.solve(cfg, dt)
                    _record(
                        checks["backend"],
                        float(np.max(np.abs(v - ref_b))),
                        pink_qp.inactive(qp, ref_b),
                    )
                except Exception:
                    pass
        runner.integrate(v)
    return [c for c in checks.values() if c.checked_steps]


def _hard_constraint_solver(
    problem: Problem, built: Built, hard: tuple[str, ...], backend: str | None
) -> tq.Solver:
    """taskqp weighted with the tasks ``hard`` as hard equality constraints."""
    levels = [[built.tasks[s.name] for s in lv if s.name not in hard] for lv in problem.levels]
    levels = [lv for lv in levels if lv]
    return tq.Solver(
        tq.Stack(levels),
        method="weighted",
        solver=backend,
        limits=built.limits,
        constraints=[built.tasks[name] for name in hard],
        damping=problem.damping,
    )


def cross_check_other(
    runner: Runner, steps: int, every: int, backend: str | None, progress=None
) -> list[CrossCheck]:
    """Another library's velocities against taskqp weighted, at that library's own states.

    ``runner`` (placo, mink) steps through its trajectory; every ``every``
    steps, taskqp weighted on ``runner.reference_problem`` (the same problem,
    with the other library's limit gain where it has no choice) solves at the
    same configuration and targets, and the largest ``|Δv|`` (Pinocchio layout,
    free-flyer included) is recorded. ``runner.hard``: tasks the other library
    holds as hard constraints, held so by taskqp too. 'free' steps are those
    where the unconstrained weighted least squares (Pink's Hessian, soft tasks
    only) already satisfies every limit.
    """
    problem = runner.reference_problem
    hard = tuple(getattr(runner, "hard", ()))
    runner.reset()
    ref = TaskqpRunner(problem, "weighted", backend)
    ref.reset()
    if hard:
        ref.engine = _hard_constraint_solver(problem, ref.built, hard, backend)
    try:
        pink_qp = _PinkQP(problem)  # limit rows, and the least squares for 'free' steps
    except ImportError:
        pink_qp = None
    own = getattr(runner, "formulation_velocity", None)
    own_check = CrossCheck(runner.label, getattr(runner, "formulation_note", "own QP rebuilt"))
    note = getattr(runner, "reference_note", "")
    reference = f"taskqp weighted {backend or ''}".rstrip()
    if hard:
        reference += f", {'+'.join(hard)} hard"
    if note:
        reference += f" ({note})"
    check = CrossCheck(runner.label, reference)
    dt = problem.dt
    for k in range(steps):
        if progress is not None:
            progress.value = k
        runner.set_time(k * dt)
        q = runner.q
        try:
            v = runner.solve()
        except Exception:
            continue
        if k % every == 0:
            ref.set_time(k * dt)
            ref.built.configuration.update(q)
            try:
                v_ref = ref.solve()
            except Exception:
                v_ref = None
            v_pin = runner.pin_velocity(v, q)
            inactive = False
            qp = None
            if pink_qp is not None:
                qp = pink_qp.qp(q, _targets_of(ref.built))
                # With hard tasks the soft least squares is no reference: no 'free' steps.
                inactive = not hard and pink_qp.inactive(qp, pink_qp.closed_form(qp))
            if v_ref is not None:
                _record(check, float(np.max(np.abs(v_pin - v_ref))), inactive)
            if own is not None and qp is not None:
                v_own = own(q, _targets_of(ref.built), qp.G, qp.h)
                if v_own is not None:
                    _record(own_check, float(np.max(np.abs(v_pin - v_own))), inactive)
        runner.integrate(v)
    return [c for c in (check, own_check) if c.checked_steps]


def _record(check: CrossCheck, diff: float, inactive: bool) -> None:
    check.checked_steps += 1
    check.max_diff_all = max(check.max_diff_all, diff)
    if inactive:
        check.inactive_steps += 1
        check.max_diff_inactive = max(check.max_diff_inactive, diff)


# ------------------------------------------------------------------ solvers
def import_everything() -> None:
    """Import taskqp's formulations, backends and limits (they are otherwise imported lazily)."""
    import importlib
    import pkgutil

    for package in ("taskqp.formulations", "taskqp.backends", "taskqp.limits"):
        module = importlib.import_module(package)
        for info in pkgutil.iter_modules(module.__path__):
            importlib.import_module(f"{package}.{info.name}")


def pink_solvers() -> list[str]:
    import qpsolvers

    return [s for s in PINK_SOLVERS_PREFERRED if s in qpsolvers.available_solvers]


#: taskqp backends benchmarked, in this order (native ones, then quadprog through qpsolvers).
#: taskqp backends timed; "kernel" is the default (solver=None): the compiled kernel.
TASKQP_SOLVERS_PREFERRED = ("kernel", "daqp", "quadprog", "proxqp", "osqp")


def taskqp_solvers() -> list[str]:
    fn = getattr(tq, "available_solvers", None)
    if fn is None:
        from taskqp.backends import available_solvers as fn
    names = set(fn())
    return [s for s in TASKQP_SOLVERS_PREFERRED if s in names]


def taskqp_methods() -> list[str]:
    methods = [m for m in ("weighted", "lexicographic") if m in tq.METHODS]
    try:
        import taskqp.formulations.weighted  # noqa: F401

        has_qp = True
    except ImportError:
        has_qp = False
    return methods if has_qp else []
