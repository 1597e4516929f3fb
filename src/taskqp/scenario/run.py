"""The control loop of a scenario run, and what it records at each step."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from ..configuration import Configuration
from ..exceptions import ScenarioError, SolverError
from ..solver import Solver
from .model import CLOSED_FORM_METHODS, Scenario
from .probes import Channel, task_measurements
from .result import JointLimits, RunResult


def run_scenario(
    scenario: Scenario,
    method: str | None = None,
    solver: str | None = None,
    steps: int | None = None,
    progress: bool = False,
) -> RunResult:
    """Run the scenario's control loop and record it.

    Args:
        scenario: The scenario (its tasks' targets are moved in place: use
            :meth:`Scenario.rebuild` for a second run from the start).
        method: Formulation (default the scenario's first declared one). The
            closed form (``nullspace``) runs without the hard limits and puts
            the constraints as its top level: that is the law it is.
        solver: QP backend name (None: taskqp's default). Ignored by the closed form.
        steps: Number of steps (default the scenario's).
        progress: Show a rich progress bar on stderr.

    Raises:
        UnknownMethodError, UnknownSolverError, UnsupportedError: from building the solver.
    """
    method = method or scenario.default_method
    n_steps = scenario.steps if steps is None else int(steps)
    if n_steps < 1:
        raise ScenarioError(f"steps must be >= 1, got {n_steps}")
    dt = scenario.dt
    ctrl = scenario.make_solver(method, solver)
    cfg = scenario.initial_configuration()
    limits = JointLimits.of(scenario, cfg)

    probes: list[tuple[Channel, Callable[[Configuration, np.ndarray], float]]] = []
    if scenario.constraints:
        for task in scenario.constraints:
            for quantity, unit, fn in task_measurements(task, dt):
                probes.append((Channel(0, task.name, quantity, unit), fn))
    for level in scenario.stack:
        for task in level.tasks:
            for quantity, unit, fn in task_measurements(task, dt):
                probes.append((Channel(level.index, task.name, quantity, unit), fn))

    nq, nv = cfg.nq, cfg.nv
    q = np.zeros((n_steps + 1, nq))
    v = np.zeros((n_steps, nv))
    errors = np.zeros((n_steps, len(probes)))
    metric_values = np.zeros((n_steps + 1, len(scenario.metrics)))
    pos_margin = np.zeros((n_steps + 1, limits.idx_q.size))
    vel_margin = np.zeros((n_steps, limits.idx_v.size))
    times = np.zeros(n_steps)
    failures: list[tuple[int, str]] = []
    active: list[list[str]] = []

    q[0] = cfg.q
    pos_margin[0] = limits.position_margins(q[0])
    if scenario.update is not None:
        scenario.update(0.0, cfg)
    metric_values[0] = [m.fn(cfg) for m in scenario.metrics]

    bar = None
    if progress:
        from rich.console import Console
        from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

        bar = Progress(
            TextColumn(f"{scenario.name} · {method}"),
            BarColumn(),
            TextColumn("{task.completed}/{task.total} steps"),
            TimeRemainingColumn(),
            console=Console(stderr=True),
            transient=True,
        )
        bar.start()
        job = bar.add_task("run", total=n_steps)
    try:
        for k in range(n_steps):
            t = k * dt
            if scenario.update is not None:
                scenario.update(t, cfg)
            start = time.perf_counter()
            try:
                vk = ctrl.solve(cfg, dt)
            except SolverError as exc:
                # A control loop cannot use a half-solved v: hold still and report.
                vk = np.zeros(nv)
                failures.append((k, str(exc)))
            times[k] = (time.perf_counter() - start) * 1e6
            report = ctrl.last_result
            active.append(list(getattr(report, "active", []) or []))
            v[k] = vk
            vel_margin[k] = limits.velocity_margins(vk)
            cfg.integrate_inplace(vk, dt)
            if scenario.update is not None:
                # targets as they stand when q_{k+1} is reached (feed-forward aims there)
                scenario.update(t + dt, cfg)
            q[k + 1] = cfg.q
            pos_margin[k + 1] = limits.position_margins(q[k + 1])
            errors[k] = [fn(cfg, vk) for _, fn in probes]
            metric_values[k + 1] = [m.fn(cfg) for m in scenario.metrics]
            if bar is not None:
                bar.advance(job)
    finally:
        if bar is not None:
            bar.stop()

    backend = str(getattr(ctrl.last_result, "backend", None) or solver or "default")
    return RunResult(
        scenario=scenario.name,
        method=method,
        solver=backend if method not in CLOSED_FORM_METHODS else "closed form",
        dt=dt,
        robot=scenario.robot.name,
        source=scenario.source,
        t=np.arange(n_steps) * dt,
        q=q,
        v=v,
        channels=[c for c, _ in probes],
        errors=errors,
        metric_names=[m.name for m in scenario.metrics],
        metric_units=[m.unit for m in scenario.metrics],
        metric_tolerances=[m.tolerance for m in scenario.metrics],
        metric_worst=[m.worst for m in scenario.metrics],
        metric_values=metric_values,
        joint_limits=limits,
        position_margin=pos_margin,
        velocity_margin=vel_margin,
        solve_time_us=times,
        failures=failures,
        limits_enforced=method not in CLOSED_FORM_METHODS and bool(scenario.limits),
        active=active,
        metric_floors=[m.floor for m in scenario.metrics],
        limit_tolerance=_limit_tolerance(ctrl, limits),
    )


def _limit_tolerance(ctrl: Solver, limits: JointLimits) -> float:
    """What the run's backend may leave past a hard limit (see RunResult.limit_tolerance)."""
    backend = ctrl.backend
    if backend is None:
        return 0.0
    finite = limits.v_max[np.isfinite(limits.v_max)]
    return float(backend.tolerance) * (1.0 + float(np.max(finite, initial=0.0)))
