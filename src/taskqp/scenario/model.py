"""What a scenario is: a robot, a stack, limits, moving targets, and its metrics."""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..configuration import Configuration
from ..exceptions import ScenarioError
from ..robot import Robot
from ..solver import METHODS, Solver
from ..stack import Stack
from ..tasks.task import BaseTask
from .loading import build_from

#: Closed-form methods: they ignore hard limits, and constraints become their top level.
CLOSED_FORM_METHODS = ("nullspace", "nullspace_successive")
#: The options of a scenario the closed form uses (it solves no QP).
CLOSED_FORM_OPTIONS = ("eps", "damping")


class UnusedOptionsWarning(UserWarning):
    """A scenario's options that the method it is run with does not use."""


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
        floor: If set, a signed quantity that must stay at or above it (a distance
            between shapes against a safety distance): the run passes this metric
            when ``min value >= floor``, the summary shows the signed minimum and
            the figure plots the value over time against the floor. Implies
            ``worst="min"``.
    """

    name: str
    unit: str
    fn: Callable[[Configuration], float]
    tolerance: float | None = None
    worst: str = "max"
    floor: float | None = None

    def __post_init__(self) -> None:
        if self.worst not in ("max", "min"):
            raise ScenarioError(f"metric {self.name!r}: worst must be 'max' or 'min'")
        if self.floor is not None:
            if self.tolerance is not None:
                raise ScenarioError(
                    f"metric {self.name!r}: give a tolerance (on |value|) or a floor (on the "
                    "signed value), not both"
                )
            self.worst = "min"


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
        constraint_tolerance: How far (m, rad) the position and orientation of a
            hard equality constraint (a frame or CoM task in ``constraints``) may
            be from its target after any step of a QP run; ``taskqp run --check``
            holds them to it. A constraint that starts off its target is held to
            it from the first step it is within it. None: not checked.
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
    constraint_tolerance: float | None = 1e-6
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
            solver: QP backend name (ignored by the closed form, which solves no QP).
            damping: Pass the scenario's ``damping`` option; False gives the closed
                form with truncation only, the law the lexicographic QP reproduces.

        Warns:
            UnusedOptionsWarning: the closed form does not take some of the
                scenario's options (those meant for the QP formulations); they are
                named, and left out of this solver only.
        """
        if method in CLOSED_FORM_METHODS:
            stack = self.stack
            if self.constraints:
                stack = Stack(
                    [list(self.constraints), *[list(lv.tasks) for lv in self.stack]],
                    ["constraints", *[lv.name for lv in self.stack]],
                )
            unused = sorted(k for k in self.options if k not in CLOSED_FORM_OPTIONS)
            if unused:
                warnings.warn(
                    f"scenario {self.name!r}: method {method!r} (closed form) does not use "
                    f"option(s) {', '.join(unused)}; they apply to the QP methods only, and "
                    f"the closed form runs with {', '.join(CLOSED_FORM_OPTIONS)} alone",
                    UnusedOptionsWarning,
                    stacklevel=2,
                )
            keep = CLOSED_FORM_OPTIONS if damping else ("eps",)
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


def load_scenario(ref: str | Path | None = None, **params: Any) -> Scenario:
    """Load and build a scenario.

    Args:
        ref: A path to a ``.py`` file, a built-in name (see
            :func:`~taskqp.scenario.builtin_scenarios`), or a name found as
            ``tasks/<name>.py`` in the current folder. None loads the default scenario.
        params: Keyword arguments passed to the file's ``build()``.

    Raises:
        ScenarioError: the file is missing, fails to import, has no ``build()``,
            ``params`` names a parameter ``build()`` does not have (the message
            lists those it has), or ``build()`` does not return a :class:`Scenario`.
    """
    scenario, source = build_from(ref, params)
    if not isinstance(scenario, Scenario):
        raise ScenarioError(
            f"build() of scenario {source!r} returned {type(scenario).__name__}, "
            "not a taskqp.Scenario"
        )
    scenario.source = source
    scenario.build_params = dict(params)
    return scenario
