"""Scenarios: a robot, a task stack, limits and targets that move over time.

A scenario file is a Python file that defines ``build() -> taskqp.Scenario``.
The ``taskqp`` command, the tests, the docs and the benchmarks all run
scenarios through :func:`run_scenario`, which steps the control loop and
records, per step, the configuration, the velocity, every task's error, the
margins to the joint limits, the solver failures and the time spent solving.

The loop at step k (time ``t_k = k·dt``):

1. ``scenario.update(t_k, cfg)`` moves the targets;
2. the formulation computes ``v_k`` at ``q_k`` (timed);
3. ``q_{k+1} = q_k ⊕ v_k dt``;
4. ``scenario.update(t_{k+1}, cfg)``, then errors, metrics and margins are
   measured at ``q_{k+1}``: a task with feed-forward aims at where its target
   is when the step ends, so that is what its error is measured against.

``update`` must therefore set targets as functions of ``t`` (calling it twice
with the same ``t`` changes nothing).
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ._joints import one_dof_indices
from .configuration import Configuration
from .exceptions import ScenarioError, SolverError, TaskqpError
from .robot import Robot
from .solve import METHODS, Solver
from .stack import Stack
from .tasks import (
    ComBoxTask,
    ComTask,
    DampingTask,
    FrameTask,
    GradientTask,
    LinearTask,
    PostureTask,
)
from .tasks.task import BaseTask, InequalityTask

#: Package holding the scenarios that ship with taskqp (the default among them).
BUILTIN_PACKAGE = "taskqp.scenarios"
#: Scenario run by ``taskqp demo``.
DEFAULT_SCENARIO = "planar_arm"
#: Closed-form methods: they ignore hard limits, and constraints become their top level.
CLOSED_FORM_METHODS = ("nullspace", "nullspace_successive")


@dataclass
class Metric:
    """A scalar measured at every configuration of a run (e.g. a sole's drift).

    Args:
        name: Label in the summary, e.g. ``"left sole drift"``.
        unit: Unit of the value (``"m"``, ``"rad"``...).
        fn: ``fn(cfg) -> float`` at the configuration after each step.
        tolerance: If set, the run passes this metric when ``max |value| <= tolerance``.
        worst: ``"max"`` if large values are bad (a drift), ``"min"`` if small ones are
            (a distance to a singularity); the summary reports that extreme.
    """

    name: str
    unit: str
    fn: Callable[[Configuration], float]
    tolerance: float | None = None
    worst: str = "max"

    def __post_init__(self) -> None:
        if self.worst not in ("max", "min"):
            raise ScenarioError(f"metric {self.name!r}: worst must be 'max' or 'min'")


@dataclass
class Scenario:
    """Everything a control loop needs, declared once.

    Args:
        name: Short name (``"talos_whole_body"``).
        robot: The robot.
        levels: Priority levels, first the most important (a :class:`~taskqp.Stack`
            or a list whose items are a task or a list of tasks).
        dt: Control period (s).
        steps: Default number of control steps.
        q_init: Initial configuration (nq); default the robot's ``q0``.
        level_names: Optional label per level, for reports.
        limits: Hard limits (``ConfigurationLimit``, ``VelocityLimit``...),
            honoured by the QP formulations and ignored by the closed form.
        constraints: Tasks held as hard constraints by the QP formulations; the
            closed form puts them as its top level instead.
        update: ``update(t, cfg)`` called before each step to move targets (t in s).
        methods: Formulations this scenario is meant for, first the default.
        metrics: Extra quantities reported per step.
        options: Keyword arguments passed to :class:`~taskqp.Solver` (``eps``, ``damping``...).
        description: One sentence for ``taskqp run`` and the docs.
    """

    name: str
    robot: Robot
    levels: Stack | Sequence[Any]
    dt: float = 0.01
    steps: int = 200
    q_init: np.ndarray | None = None
    level_names: Sequence[str] | None = None
    limits: Sequence[Any] = ()
    constraints: Sequence[BaseTask] = ()
    update: Callable[[float, Configuration], None] | None = None
    methods: tuple[str, ...] = ("nullspace",)
    metrics: Sequence[Metric] = ()
    options: dict[str, Any] = field(default_factory=dict)
    description: str = ""
    #: Where the scenario came from (file path or built-in name); set by :func:`load_scenario`.
    source: str = ""
    #: Keyword arguments its ``build()`` was called with; set by :func:`load_scenario`.
    build_params: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.robot, Robot):
            raise ScenarioError(
                f"scenario {self.name!r}: robot must be a taskqp.Robot, got "
                f"{type(self.robot).__name__}"
            )
        self.stack = (
            self.levels
            if isinstance(self.levels, Stack)
            else Stack(list(self.levels), self.level_names)
        )
        unknown = [m for m in self.methods if m not in METHODS]
        if not self.methods or unknown:
            raise ScenarioError(
                f"scenario {self.name!r} declares unknown methods {unknown}; "
                f"choose among {', '.join(METHODS)}"
            )
        if self.dt <= 0 or int(self.steps) < 1:
            raise ScenarioError(
                f"scenario {self.name!r} needs dt > 0 s and steps >= 1 "
                f"(got dt={self.dt}, steps={self.steps})"
            )
        self.steps = int(self.steps)

    @property
    def default_method(self) -> str:
        """The first declared method."""
        return self.methods[0]

    @property
    def duration(self) -> float:
        """Default run length (s)."""
        return self.steps * self.dt

    def initial_configuration(self) -> Configuration:
        """A fresh configuration at ``q_init``."""
        return Configuration(self.robot, self.q_init)

    def rebuild(self) -> Scenario:
        """A fresh copy (new task objects, targets reset) from the same source."""
        if not self.source:
            raise ScenarioError(
                f"scenario {self.name!r} was not loaded with load_scenario(); "
                "build a fresh one yourself"
            )
        return load_scenario(self.source, **self.build_params)

    def make_solver(self, method: str, solver: str | None = None, damping: bool = True) -> Solver:
        """A :class:`~taskqp.Solver` for ``method`` (the closed form drops the limits).

        Args:
            method: Formulation name.
            solver: QP backend name (ignored by the closed form).
            damping: Pass the scenario's ``damping`` option; False gives the closed
                form with truncation only, the law the lexicographic QP reproduces.
        """
        if method in CLOSED_FORM_METHODS:
            stack = self.stack
            if self.constraints:
                stack = Stack(
                    [list(self.constraints), *[list(lv.tasks) for lv in self.stack]],
                    ["constraints", *[lv.name for lv in self.stack]],
                )
            keep = ("eps", "damping") if damping else ("eps",)
            options = {k: v for k, v in self.options.items() if k in keep}
            return Solver(stack, method=method, **options)
        return Solver(
            self.stack,
            method=method,
            solver=solver,
            limits=list(self.limits),
            constraints=list(self.constraints),
            **self.options,
        )


# --------------------------------------------------------------------- loading
def builtin_scenarios() -> list[str]:
    """Names of the scenarios shipped inside the package."""
    folder = Path(__file__).parent / "scenarios"
    return sorted(p.stem for p in folder.glob("*.py") if not p.stem.startswith("_"))


def _import_file(path: Path) -> Any:
    mod_name = f"taskqp_scenario_{path.stem}_{abs(hash(str(path.resolve())))}"
    spec = importlib.util.spec_from_file_location(mod_name, path)
    if spec is None or spec.loader is None:
        raise ScenarioError(f"cannot import scenario file {str(path)!r}; is it a .py file?")
    module = importlib.util.module_from_spec(spec)
    sys.modules[mod_name] = module
    try:
        spec.loader.exec_module(module)
    except TaskqpError:
        raise
    except Exception as exc:
        del sys.modules[mod_name]
        raise ScenarioError(
            f"scenario file {str(path)!r} failed to import: {type(exc).__name__}: {exc}"
        ) from exc
    return module


def _resolve(ref: str) -> tuple[Any, str]:
    path = Path(ref)
    if path.suffix == ".py" or path.exists():
        if not path.is_file():
            raise ScenarioError(
                f"scenario file {ref!r} does not exist; give the path to a .py file that "
                f"defines build(), or a built-in name: {', '.join(builtin_scenarios())}"
            )
        return _import_file(path), str(path.resolve())
    if ref in builtin_scenarios():
        return importlib.import_module(f"{BUILTIN_PACKAGE}.{ref}"), ref
    local = Path("tasks") / f"{ref}.py"
    if local.is_file():
        return _import_file(local), str(local.resolve())
    raise ScenarioError(
        f"no scenario named {ref!r}: it is neither a file nor a built-in scenario "
        f"({', '.join(builtin_scenarios())}) nor tasks/{ref}.py in the current folder; "
        "give the path to a scenario file, e.g. tasks/talos_whole_body.py"
    )


def build_parameters(build: Callable[..., Any]) -> dict[str, Any]:
    """Keyword parameters of a scenario's ``build()`` and their defaults (``...`` if none)."""
    import inspect

    out: dict[str, Any] = {}
    for name, p in inspect.signature(build).parameters.items():
        if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY):
            out[name] = ... if p.default is p.empty else p.default
    return out


def _check_params(build: Callable[..., Any], params: dict[str, Any], source: str) -> None:
    import inspect

    kinds = [p.kind for p in inspect.signature(build).parameters.values()]
    if inspect.Parameter.VAR_KEYWORD in kinds:
        return  # build(**kwargs) takes any name
    accepted = build_parameters(build)
    unknown = [name for name in params if name not in accepted]
    if unknown:
        listing = ", ".join(
            name if default is ... else f"{name}={default!r}" for name, default in accepted.items()
        )
        raise ScenarioError(
            f"scenario {source!r} has no parameter {', '.join(map(repr, unknown))}; its build() "
            + (f"accepts: {listing}" if listing else "takes no parameters")
        )


def load_scenario(ref: str | Path | None = None, **params: Any) -> Scenario:
    """Load and build a scenario.

    Args:
        ref: A path to a ``.py`` file, a built-in name (see :func:`builtin_scenarios`),
            or a name found as ``tasks/<name>.py`` in the current folder.
            None loads the default scenario.
        params: Keyword arguments passed to the file's ``build()``.

    Raises:
        ScenarioError: the file is missing, fails to import, has no ``build()``,
            ``params`` names a parameter ``build()`` does not have (the message
            lists those it has), or ``build()`` does not return a :class:`Scenario`.
    """
    ref = DEFAULT_SCENARIO if ref is None else str(ref)
    module, source = _resolve(ref)
    build = getattr(module, "build", None)
    if not callable(build):
        raise ScenarioError(
            f"scenario {source!r} does not define build(); add "
            "`def build() -> taskqp.Scenario:` that returns the robot, stack and limits"
        )
    _check_params(build, params, source)
    try:
        scenario = build(**params)
    except TaskqpError:
        raise
    except TypeError as exc:
        raise ScenarioError(f"scenario {source!r}: build({params or ''}) failed: {exc}") from exc
    if not isinstance(scenario, Scenario):
        raise ScenarioError(
            f"build() of scenario {source!r} returned {type(scenario).__name__}, "
            "not a taskqp.Scenario"
        )
    scenario.source = source
    scenario.build_params = dict(params)
    return scenario


# ------------------------------------------------------------------ measuring
@dataclass(frozen=True)
class Channel:
    """One measured task quantity: ``level`` (1-based; 0 = hard constraints), task, what, unit."""

    level: int
    task: str
    quantity: str
    unit: str

    @property
    def label(self) -> str:
        """``"L2 frame:arm_left_7_link position"``."""
        return f"L{self.level} {self.task} {self.quantity}"

    @property
    def quantity_after_task(self) -> str:
        """The quantity without the word that ends the task's name.

        A gradient task named "joint-limit cost" measures a "cost value": read
        together they say "joint-limit cost value", not "cost cost value"; a
        posture task named "posture" measures its "posture": "" (nothing to add).
        """
        task_words, words = self.task.lower().split(), self.quantity.split()
        if task_words and words and task_words[-1] == words[0].lower():
            return " ".join(words[1:])
        return self.quantity


def _active(cost: Any, m: int) -> np.ndarray:
    return np.broadcast_to(np.asarray(cost, dtype=float), (m,)) > 0


def _box_violation(x: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> float:
    """Distance from ``x`` to the box (0 inside)."""
    return float(np.linalg.norm(np.maximum(0.0, lower - x) + np.maximum(0.0, x - upper)))


def _task_probes(
    task: BaseTask, dt: float
) -> list[tuple[str, str, Callable[[Configuration, np.ndarray], float]]]:
    """``(quantity, unit, fn(cfg, v))`` for each reported quantity of ``task``."""
    if isinstance(task, FrameTask):
        probes: list[tuple[str, str, Callable[[Configuration, np.ndarray], float]]] = []
        pos = _active(task.position_cost, 3)
        rot = _active(task.orientation_cost, 3)

        def position(c: Configuration, v: np.ndarray) -> float:
            # Measured on the translation itself (in the target's axes), not on the
            # log6 the task uses: log6 mixes in the rotation error.
            pose = c.get_transform_frame_to_world(task.frame)
            target = task.target_or_raise()
            delta = target.rotation.T @ (pose.translation - target.translation)
            return float(np.linalg.norm(delta[pos]))

        def orientation(c: Configuration, v: np.ndarray) -> float:
            pose = c.get_transform_frame_to_world(task.frame)
            target = task.target_or_raise()
            return float(np.linalg.norm(pin.log3(target.rotation.T @ pose.rotation)[rot]))

        if pos.any():
            probes.append(("position", "m", position))
        if rot.any():
            probes.append(("orientation", "rad", orientation))
        return probes
    if isinstance(task, ComTask):
        axes = _active(task.cost, 3)
        return [("position", "m", lambda c, v: float(np.linalg.norm(task.compute_error(c)[axes])))]
    if isinstance(task, PostureTask):
        return [("posture", "rad", lambda c, v: float(np.linalg.norm(task.compute_error(c))))]
    if isinstance(task, GradientTask):
        return [
            (
                "cost value",
                "",
                lambda c, v: float(sum(w * fn.value(c) for w, fn in task.terms)),
            )
        ]
    if isinstance(task, DampingTask):
        return [("speed", "rad/s", lambda c, v: float(np.linalg.norm(v)))]
    if isinstance(task, LinearTask):
        return [("residual", "", lambda c, v: float(np.linalg.norm(task.A @ v - task.b)))]
    if isinstance(task, ComBoxTask):
        # read the box at each call: set_box() may move it during a run
        return [
            (
                "outside box",
                "m",
                lambda c, v: _box_violation(c.get_com_in_world(), task.lower, task.upper),
            )
        ]
    if isinstance(task, InequalityTask):

        def violation(c: Configuration, v: np.ndarray) -> float:
            rows = task.compute_bounds(c, dt)
            # how far the applied v lies outside the bounds on A v
            Av = rows.A @ v
            return float(
                np.max(
                    np.maximum(0.0, rows.lower - Av) + np.maximum(0.0, Av - rows.upper), initial=0.0
                )
            )

        return [("bound violation", "", violation)]
    if hasattr(task, "compute_error"):
        return [("error", "", lambda c, v: float(np.linalg.norm(task.compute_error(c))))]
    return []


@dataclass
class JointLimits:
    """Position and velocity limits of the one-DoF joints, as a run measures them."""

    names: list[str]
    idx_q: np.ndarray
    idx_v: np.ndarray
    q_lower: np.ndarray
    q_upper: np.ndarray
    v_max: np.ndarray

    @classmethod
    def of(cls, scenario: Scenario, cfg: Configuration) -> JointLimits:
        model = cfg.model
        iq, iv, names = one_dof_indices(cfg)
        v_max = np.asarray(model.velocityLimit, dtype=float)[iv]
        q_lower = np.asarray(model.lowerPositionLimit, dtype=float)[iq]
        q_upper = np.asarray(model.upperPositionLimit, dtype=float)[iq]
        # A scenario's own limits (tighter than the model's) are what its run is held to.
        for limit in scenario.limits:
            custom = getattr(limit, "v_max", None)
            if custom is not None and np.size(custom) in (1, cfg.nv):
                custom = np.broadcast_to(np.abs(np.asarray(custom, dtype=float)), (cfg.nv,))
                v_max = np.minimum(v_max, custom[iv])
            lo, hi = getattr(limit, "q_min", None), getattr(limit, "q_max", None)
            if lo is not None and hi is not None and np.size(lo) == cfg.nq:
                q_lower = np.maximum(q_lower, np.asarray(lo, dtype=float)[iq])
                q_upper = np.minimum(q_upper, np.asarray(hi, dtype=float)[iq])
        return cls(names, iq, iv, q_lower, q_upper, v_max)

    def position_margins(self, q: np.ndarray) -> np.ndarray:
        """``min(q − q_min, q_max − q)`` per joint (rad or m; < 0 = violated; inf if unlimited)."""
        x = q[self.idx_q]
        with np.errstate(invalid="ignore"):
            m = np.minimum(x - self.q_lower, self.q_upper - x)
        return np.where(np.isfinite(m), m, np.inf)

    def velocity_margins(self, v: np.ndarray) -> np.ndarray:
        """``v_max − |v|`` per joint (rad/s or m/s; < 0 = violated; inf if unlimited)."""
        m = self.v_max - np.abs(v[self.idx_v])
        return np.where(np.isfinite(m) & (self.v_max > 0), m, np.inf)


@dataclass
class RunResult:
    """What a run recorded. Arrays are per step (``steps``) or per sample (``steps + 1``).

    Attributes:
        t: Time of each step (steps,), s.
        q: Configurations (steps + 1, nq), ``q[0]`` the initial one.
        v: Velocities (steps, nv), rad/s or m/s.
        channels: What each column of ``errors`` measures (level, task, quantity, unit).
        errors: Task errors after each step (steps, n_channels), in each channel's unit.
        metrics: The scenario's metrics; ``metric_values`` (steps + 1, n_metrics).
        joint_limits: Limits of the one-DoF joints; ``position_margin`` (steps + 1, n_joints)
            and ``velocity_margin`` (steps, n_joints) against them.
        solve_time_us: Wall time of each solve (steps,), µs.
        failures: ``(step, message)`` of each step whose solver failed (the loop then holds v = 0).
    """

    scenario: str
    method: str
    solver: str
    dt: float
    robot: str
    source: str
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    channels: list[Channel]
    errors: np.ndarray
    metric_names: list[str]
    metric_units: list[str]
    metric_tolerances: list[float | None]
    metric_worst: list[str]
    metric_values: np.ndarray
    joint_limits: JointLimits
    position_margin: np.ndarray
    velocity_margin: np.ndarray
    solve_time_us: np.ndarray
    failures: list[tuple[int, str]]
    limits_enforced: bool
    #: Per step, the hard limits / inequality rows the QP found active (empty for the closed form).
    active: list[list[str]] = field(default_factory=list)

    @property
    def active_steps(self) -> np.ndarray:
        """Boolean (steps,): a hard limit or inequality was active at the step."""
        if not self.active:
            return np.zeros(self.steps, dtype=bool)
        return np.array([bool(a) for a in self.active])

    @property
    def steps(self) -> int:
        """Number of control steps."""
        return int(self.v.shape[0])

    @property
    def levels(self) -> list[int]:
        """Levels that have at least one channel."""
        return sorted({c.level for c in self.channels})

    def channel(self, quantity_label: str) -> np.ndarray:
        """Errors of the channel whose label contains ``quantity_label`` (first match)."""
        for i, c in enumerate(self.channels):
            if quantity_label in c.label:
                return self.errors[:, i]
        raise KeyError(
            f"no channel {quantity_label!r}; channels: {[c.label for c in self.channels]}"
        )

    def metric(self, name: str) -> np.ndarray:
        """Values of a metric (steps + 1)."""
        if name not in self.metric_names:
            raise KeyError(f"no metric {name!r}; metrics: {self.metric_names}")
        return self.metric_values[:, self.metric_names.index(name)]

    @property
    def worst_position_margin(self) -> tuple[float, str]:
        """Smallest joint-position margin over the run and its joint (rad or m)."""
        return _worst(self.position_margin, self.joint_limits.names)

    @property
    def worst_velocity_margin(self) -> tuple[float, str]:
        """Smallest velocity margin over the run and its joint (rad/s or m/s)."""
        return _worst(self.velocity_margin, self.joint_limits.names)


def _worst(margins: np.ndarray, names: list[str]) -> tuple[float, str]:
    if margins.size == 0 or not np.isfinite(margins).any():
        return float("inf"), ""
    flat = int(np.argmin(margins))
    return float(margins.flat[flat]), names[flat % margins.shape[1]]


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
            for quantity, unit, fn in _task_probes(task, dt):
                probes.append((Channel(0, task.name, quantity, unit), fn))
    for level in scenario.stack:
        for task in level.tasks:
            for quantity, unit, fn in _task_probes(task, dt):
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
    )
