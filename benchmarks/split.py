"""Where a step's time goes: kinematics, task rows, limits, solver (an instrumented run).

Only public calls are wrapped: the configuration's update, the tasks' and
limits' row methods, and for taskqp the QP backend the solver names
(:attr:`taskqp.Solver.backend`); Pink's and mink's QP through the
``qpsolvers`` module they call.
"""

from __future__ import annotations

import functools
import sys
import time
from collections.abc import Callable

from runners import NumpyPinvRunner, PinkRunner, Runner, TaskqpRunner

import taskqp as tq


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


def _instrument_taskqp(
    runner: TaskqpRunner | NumpyPinvRunner, buckets: _Buckets
) -> Callable[[], None]:
    cfg = runner.built.configuration
    cfg.update = buckets.wrap("kinematics", cfg.update)
    for task in runner.built.tasks.values():
        for name in (
            "compute_rows",
            "compute_rows_unchecked",
            "compute_error_and_jacobian",  # what the compiled kernel's layout calls
            "compute_error",
            "compute_jacobian",
            "compute_bounds",
        ):
            if hasattr(task, name):
                setattr(task, name, buckets.wrap("task rows", getattr(task, name)))
    for lim in runner.built.limits:
        lim.compute_bounds = buckets.wrap("limits", lim.compute_bounds)
    # The backend the solver names in public (None for the closed form; for the
    # compiled kernel a description with nothing to call: the kernel's QP time
    # then stays in "overhead"). Level QPs a fallback backend re-solves after a
    # failure are not in "solver" either: they are rare, and counted in reports.
    engine: tq.Solver | None = getattr(runner, "engine", None)
    backend = engine.backend if engine is not None else None
    for name in ("solve", "solve_hierarchy"):
        if backend is not None and callable(getattr(backend, name, None)):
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
