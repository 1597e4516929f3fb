"""The control loop of a scenario run, and what it records at each step."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field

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
    ctrl = scenario.make_solver(method, solver)
    cfg = scenario.initial_configuration()
    limits = JointLimits.of(scenario, cfg)
    probes = _probes(scenario)
    trace = _Trace.empty(n_steps, cfg, len(probes), len(scenario.metrics), limits)
    _record_start(scenario, cfg, limits, trace)
    with _progress_bar(progress, f"{scenario.name} · {method}", n_steps) as advance:
        for k in range(n_steps):
            _step(k, scenario, ctrl, cfg, limits, probes, trace)
            advance()
    return _result(scenario, method, solver, ctrl, limits, probes, trace)


#: A task's measured quantity: its channel, and ``fn(cfg, v)`` that reads it.
Probe = tuple[Channel, Callable[[Configuration, np.ndarray], float]]


def _probes(scenario: Scenario) -> list[Probe]:
    """What each step records of each task: the constraints' (level 0), then each level's."""
    dt = scenario.dt
    probes: list[Probe] = []
    if scenario.constraints:
        for task in scenario.constraints:
            for quantity, unit, fn in task_measurements(task, dt):
                probes.append((Channel(0, task.name, quantity, unit), fn))
    for level in scenario.stack:
        for task in level.tasks:
            for quantity, unit, fn in task_measurements(task, dt):
                probes.append((Channel(level.index, task.name, quantity, unit), fn))
    return probes


@dataclass
class _Trace:
    """What a run records: one row per step, or per configuration (one more than steps)."""

    q: np.ndarray
    v: np.ndarray
    errors: np.ndarray
    metric_values: np.ndarray
    pos_margin: np.ndarray
    vel_margin: np.ndarray
    times: np.ndarray
    failures: list[tuple[int, str]] = field(default_factory=list)
    active: list[list[str]] = field(default_factory=list)

    @classmethod
    def empty(
        cls, n_steps: int, cfg: Configuration, n_probes: int, n_metrics: int, limits: JointLimits
    ) -> _Trace:
        return cls(
            q=np.zeros((n_steps + 1, cfg.nq)),
            v=np.zeros((n_steps, cfg.nv)),
            errors=np.zeros((n_steps, n_probes)),
            metric_values=np.zeros((n_steps + 1, n_metrics)),
            pos_margin=np.zeros((n_steps + 1, limits.idx_q.size)),
            vel_margin=np.zeros((n_steps, limits.idx_v.size)),
            times=np.zeros(n_steps),
        )


def _record_start(
    scenario: Scenario, cfg: Configuration, limits: JointLimits, trace: _Trace
) -> None:
    """The first configuration's row, its targets set for time 0."""
    trace.q[0] = cfg.q
    trace.pos_margin[0] = limits.position_margins(trace.q[0])
    if scenario.update is not None:
        scenario.update(0.0, cfg)
    trace.metric_values[0] = [m.fn(cfg) for m in scenario.metrics]


def _step(
    k: int,
    scenario: Scenario,
    ctrl: Solver,
    cfg: Configuration,
    limits: JointLimits,
    probes: list[Probe],
    trace: _Trace,
) -> None:
    """Step ``k``: solve (timed), integrate, and record the step and the configuration reached."""
    dt = scenario.dt
    t = k * dt
    if scenario.update is not None:
        scenario.update(t, cfg)
    start = time.perf_counter()
    try:
        vk = ctrl.solve(cfg, dt)
    except SolverError as exc:
        # A control loop cannot use a half-solved v: hold still and report.
        vk = np.zeros(cfg.nv)
        trace.failures.append((k, str(exc)))
    trace.times[k] = (time.perf_counter() - start) * 1e6
    report = ctrl.last_result
    trace.active.append(list(getattr(report, "active", []) or []))
    trace.v[k] = vk
    trace.vel_margin[k] = limits.velocity_margins(vk)
    cfg.integrate_inplace(vk, dt)
    if scenario.update is not None:
        # targets as they stand when q_{k+1} is reached (feed-forward aims there)
        scenario.update(t + dt, cfg)
    trace.q[k + 1] = cfg.q
    trace.pos_margin[k + 1] = limits.position_margins(trace.q[k + 1])
    trace.errors[k] = [fn(cfg, vk) for _, fn in probes]
    trace.metric_values[k + 1] = [m.fn(cfg) for m in scenario.metrics]


@contextmanager
def _progress_bar(enabled: bool, label: str, total: int) -> Iterator[Callable[[], None]]:
    """A rich progress bar on stderr (gone when done); yields the call that advances it."""
    if not enabled:
        yield lambda: None
        return
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    bar = Progress(
        TextColumn(label),
        BarColumn(),
        TextColumn("{task.completed}/{task.total} steps"),
        TimeRemainingColumn(),
        console=Console(stderr=True),
        transient=True,
    )
    bar.start()
    job = bar.add_task("run", total=total)
    try:
        yield lambda: bar.advance(job)
    finally:
        bar.stop()


def _result(
    scenario: Scenario,
    method: str,
    solver: str | None,
    ctrl: Solver,
    limits: JointLimits,
    probes: list[Probe],
    trace: _Trace,
) -> RunResult:
    backend = str(getattr(ctrl.last_result, "backend", None) or solver or "default")
    metrics = scenario.metrics
    return RunResult(
        scenario=scenario.name,
        method=method,
        solver=backend if method not in CLOSED_FORM_METHODS else "closed form",
        dt=scenario.dt,
        robot=scenario.robot.name,
        source=scenario.source,
        t=np.arange(trace.times.size) * scenario.dt,
        q=trace.q,
        v=trace.v,
        channels=[c for c, _ in probes],
        errors=trace.errors,
        metric_names=[m.name for m in metrics],
        metric_units=[m.unit for m in metrics],
        metric_tolerances=[m.tolerance for m in metrics],
        metric_worst=[m.worst for m in metrics],
        metric_values=trace.metric_values,
        joint_limits=limits,
        position_margin=trace.pos_margin,
        velocity_margin=trace.vel_margin,
        solve_time_us=trace.times,
        failures=trace.failures,
        limits_enforced=method not in CLOSED_FORM_METHODS and bool(scenario.limits),
        active=trace.active,
        metric_floors=[m.floor for m in metrics],
        limit_tolerance=_limit_tolerance(ctrl, limits),
        constraint_tolerance=(
            None if method in CLOSED_FORM_METHODS else scenario.constraint_tolerance
        ),
    )


def _limit_tolerance(ctrl: Solver, limits: JointLimits) -> float:
    """What the run's backend may leave past a hard limit (see RunResult.limit_tolerance)."""
    backend = ctrl.backend
    if backend is None:
        return 0.0
    finite = limits.v_max[np.isfinite(limits.v_max)]
    return float(backend.tolerance) * (1.0 + float(np.max(finite, initial=0.0)))
