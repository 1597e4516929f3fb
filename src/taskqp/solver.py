"""The front door: ``tq.solve`` and the stateful ``tq.Solver``."""

from __future__ import annotations

import os
import sys
import warnings
from collections.abc import Sequence
from types import FrameType
from typing import Any

import numpy as np

from . import kernel
from ._validation import all_finite, as_list, check_dt, plain
from .configuration import (
    AnyConfiguration,
    Configuration,
    JointSpaceConfiguration,
    as_configuration,
)
from .exceptions import (
    InfeasibleError,
    InvalidInputError,
    NonFiniteError,
    StackError,
    UnknownMethodError,
    UnsupportedError,
    WrongTypeError,
)
from .formulations.spec import FormulationSpec
from .limits.box import check_limits
from .limits.configuration import OutsideLimitsWarning
from .limits.limit import Limit
from .linalg import DEFAULT_EPS
from .problem.projection import ConstraintProjection, ProjectionReport
from .stack import Stack, as_stack
from .tasks.task import BaseTask

#: Formulation names accepted by ``method=``.
METHODS = ("lexicographic", "weighted", "nullspace", "nullspace_successive", "sns")


#: Options only the null-space cascade reads; DAQP's hierarchical mode has its own
#: solve, so given with ``native_hierarchy=True`` they would be ignored.
_CASCADE_ONLY = ("fast_path", "on_infeasible", "regularization", "feasibility_tolerance")


def _is_backend_name(name: str) -> bool:
    from .backends.registry import is_backend_name

    return is_backend_name(name)


def _check_method(method: str) -> str:
    if method not in METHODS:
        choices = ", ".join(repr(m) for m in METHODS)
        if isinstance(method, str) and _is_backend_name(method):
            raise UnknownMethodError(
                f"unknown method {method!r}: {method!r} is a QP backend; did you mean "
                f"solver={method!r}? (the fourth positional argument of tq.solve is the "
                f"method: {choices}; pass the backend by keyword, solver={method!r})"
            )
        raise UnknownMethodError(f"unknown method {method!r}; choose one of {choices}")
    return method


def _caller_level() -> int:
    """``stacklevel`` that points a warning at the first frame outside taskqp."""
    package = os.path.dirname(os.path.abspath(__file__))
    frame: FrameType | None = sys._getframe(1)
    level = 1
    while frame is not None and os.path.abspath(frame.f_code.co_filename).startswith(package):
        frame, level = frame.f_back, level + 1
    return level


def _check_nonnegative_scalar(value: Any, name: str) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{name} must be a number, got {value!r}") from exc
    if not np.isfinite(x) or x < 0.0:
        raise InvalidInputError(f"{name} must be finite and >= 0, got {plain(value)}")
    return x


class Solver:
    """A stack, a formulation and a backend, kept across control steps.

    Keeps the backend's workspace and warm start between calls to :meth:`solve`.

    Args:
        stack: The task stack (levels first-to-last in priority).
        method: ``"lexicographic"`` (strict priorities, QP), ``"weighted"``
            (one QP), ``"nullspace"`` (closed form, reference),
            ``"nullspace_successive"`` (the successive-projection formula) or
            ``"sns"`` (Saturation in the Null Space: the closed form inside the
            limits' velocity box, with task scaling; option ``optimal=True``).
        solver: None (default) or ``"kernel"``: the compiled kernel runs the whole
            cascade / weighted QP. Any backend name (see
            :func:`taskqp.available_solvers`) runs the Python formulation with that
            backend's level QPs.
        limits: Hard limits (``ConfigurationLimit``, ``VelocityLimit``...): a list,
            or one limit.
        constraints: Tasks held as hard equalities/inequalities: a list, or one task.
        eps: Singular-value truncation threshold of the closed form and of
            the lexicographic null-space bases.
        damping: Closed form and lexicographic QP: the damped inverse's λ (each level
            inverts σ as σ/(σ² + λ²)). Weighted QP: the ``½ λ‖v‖²`` regulariser.
        backend_options: Settings passed to the backend by name, e.g.
            ``{"max_iter": 200}`` for osqp, ``{"eps_abs": 1e-8}`` for proxqp.
        project_constraints: Hold the hard frame and CoM constraints at the
            position level, not only the velocity level: the returned velocity
            is corrected so that ``q ⊕ v dt`` lands on them (Gauss–Newton on their
            rows, inside the velocity box; ``last_result.projection`` reports
            it). True (default: 1e-7 m / rad, 3 iterations at most), False, or a
            :class:`~taskqp.ConstraintProjection` with other settings.
        **options: Formulation options (``fast_path``, ``on_infeasible``,
            ``native_hierarchy``...; see the formulation classes).
    """

    def __init__(
        self,
        stack: Stack | Sequence,
        method: str = "lexicographic",
        solver: str | None = None,
        limits: Sequence[Any] | Limit | None = None,
        constraints: Sequence[Any] | BaseTask | None = None,
        eps: float = DEFAULT_EPS,
        damping: float | None = None,
        backend_options: dict[str, Any] | None = None,
        project_constraints: bool | ConstraintProjection = True,
        **options: Any,
    ) -> None:
        _check_not_pink_order(stack, "tq.Solver", "tq.Solver(stack, ...).solve(configuration, dt)")
        self.stack = as_stack(stack)
        self.backend_options = dict(backend_options or {})
        self.method = _check_method(method)
        self.solver_name = solver
        # One limit or one task is the one-element list (it cannot mean anything else).
        self.limits: list[Limit] = as_list(limits)
        self.constraints = as_list(constraints)
        _check_constraints_not_in_stack(self.constraints, self.stack)
        check_limits(self.limits)
        self.eps = _check_nonnegative_scalar(eps, "eps (singular-value threshold)")
        self.damping = None if damping is None else _check_nonnegative_scalar(damping, "damping")
        self.options = options
        #: What the formulation is given (it never reads the Solver back).
        self.spec = FormulationSpec(
            self.stack,
            tuple(self.limits),
            tuple(self.constraints),
            self.eps,
            self.damping,
            self.solver_name,
            self.backend_options,
            self.options,
        )
        self._impl: Any = None
        self._projector = _projector_for(project_constraints, self.constraints, self.eps)
        self._projected_rows: tuple[int, list[Any]] = (-1, [])  # (layout generation, rows)
        self.last_velocity: np.ndarray | None = None
        self.last_result: Any = None
        #: Check the range at the next solve: the first one, then each while outside.
        self._check_range = bool(self.limits)
        # The limits that remember the velocity applied (the others' hook does nothing).
        self._remembering = [
            limit
            for limit in self.limits
            if getattr(type(limit), "set_previous_velocity", None)
            is not Limit.set_previous_velocity
        ]
        self._warned_outside = False
        if self.method == "sns":
            from .formulations.sns import make_sns

            self._impl = make_sns(self.spec)
        elif self.method.startswith("nullspace"):
            if self.limits or self.constraints:
                raise UnsupportedError(
                    f"method={self.method!r} (closed form) cannot honour limits or hard "
                    "constraints; use method='lexicographic' or 'weighted', or drop them"
                )
            if self.options or self.backend_options:
                given = sorted(self.options) + (["backend_options"] if backend_options else [])
                raise UnsupportedError(
                    f"method={self.method!r} (closed form) takes no option(s) "
                    f"{', '.join(given)}: it solves no QP. Its settings are eps= and damping=; "
                    "drop the others, or use method='lexicographic' for QP options"
                )
            from .formulations.nullspace import NullSpaceLaw

            variant = "successive" if self.method == "nullspace_successive" else "recursive"
            self._impl = NullSpaceLaw(self.spec, variant)
        else:
            self._impl = self._make_qp()

    def _make_qp(self) -> Any:
        import inspect

        compiled = self._uses_kernel()
        Formulation: type[Any]
        if self.method == "weighted":
            if compiled:
                from .formulations.compiled import CompiledWeighted as Formulation
            else:
                from .formulations.weighted import WeightedQP as Formulation
        elif compiled:
            from .formulations.compiled import CompiledLexicographic as Formulation
        else:
            from .formulations.lexicographic import LexicographicQP as Formulation
        accepted = [p for p in inspect.signature(Formulation).parameters if p != "spec"]
        unknown = sorted(set(self.options) - set(accepted))
        if unknown:
            # A bare TypeError would not say which options exist; backend settings go
            # through a ready backend: solver=taskqp.backends.get_backend(name, **settings).
            raise UnsupportedError(
                f"method {self.method!r} does not take option(s) {', '.join(unknown)}; "
                f"it takes: {', '.join(accepted)}. For backend settings pass "
                "backend_options={...} in the backend's own names, e.g. "
                "{'iter_limit': 200} for daqp, {'max_iter': 200} for osqp or proxqp"
            )
        if self.options.get("native_hierarchy"):
            self._check_native_options()
        return Formulation(self.spec, **self.options)

    def _check_native_options(self) -> None:
        """DAQP's hierarchical mode reads none of the cascade's options: refuse them."""
        ignored = [k for k in _CASCADE_ONLY if k in self.options]
        if self.options.get("on_infeasible") == "raise":
            ignored.remove("on_infeasible")  # what the native mode does anyway
        if self.backend_options:
            ignored.append("backend_options")
        if self.eps != DEFAULT_EPS:
            ignored.append("eps")  # no singular-value truncation in DAQP's hierarchy
        if self.damping is not None:
            ignored.append("damping")
        if ignored:
            raise UnsupportedError(
                f"native_hierarchy=True (one DAQP hierarchical call) does not use "
                f"{', '.join(ignored)}: those set the null-space cascade. Drop them, or drop "
                "native_hierarchy=True to run the cascade (with solver='daqp' if you want DAQP)"
            )

    def _uses_kernel(self) -> bool:
        """``solver=None`` (the default) and ``solver="kernel"`` run the compiled kernel.

        Without a built kernel the default falls back to the Python cascade on
        DAQP (with a warning); asking for ``"kernel"`` by name then raises.
        """
        name = self.solver_name
        asked = isinstance(name, str) and name.lower() == kernel.NAME
        if not (asked or name is None):
            return False
        if asked:
            if self.backend_options:
                raise UnsupportedError(
                    "solver='kernel' takes no backend_options; its settings are the "
                    "formulation's options (fast_path, regularization, ...)"
                )
            kernel.module()  # a clear error when it was not built
            return True
        if self.options.get("native_hierarchy") or self.backend_options:
            return False  # DAQP's own hierarchy, or settings meant for the default backend
        if not kernel.available():
            kernel.warn_missing()
            return False
        return True

    @property
    def layout(self) -> Any:
        """The formulation's :class:`~taskqp.problem.ProblemLayout` (None before the first solve).

        ``solver.layout.level(k)`` shows level k's rows at the last configuration solved.
        """
        return getattr(self._impl, "layout", None)

    @property
    def backend(self) -> Any:
        """The QP backend the formulation solves with (None for the closed form).

        Its ``name``, ``exact`` and ``tolerance`` say which solver answered and how
        closely; for the compiled kernel it describes the kernel.
        """
        return getattr(self._impl, "backend", None)

    def solve(self, configuration: AnyConfiguration | Any, dt: float) -> np.ndarray:
        """Joint velocity (nv, rad/s or m/s) that realises the stack at ``configuration``.

        Args:
            configuration: Current :class:`~taskqp.Configuration`, or a plain
                joint vector ``q`` for stacks that need no robot model.
            dt: Control period (s); task rows ask for ``gain · error / dt``.
        """
        dt = check_dt(dt)
        cfg = as_configuration(configuration)
        try:
            v = self._impl.solve(cfg, dt)
        except InfeasibleError as exc:
            hint = _off_couplings(cfg)
            if not hint:
                raise
            raise InfeasibleError(
                f"{exc}; {hint}", exc.backend, exc.status, exc.level, exc.conflicting
            ) from exc
        self.last_result = getattr(self._impl, "last_result", None)  # None for the closed form
        if not all_finite(v):
            raise NonFiniteError(
                f"method {self.method!r} produced a non-finite velocity; this is a bug, "
                "please report it with the stack and configuration"
            )
        if self._projector is not None:
            v = self._project_step(cfg, v, dt)
        self.last_velocity = v
        for limit in self._remembering:
            limit.set_previous_velocity(v)
        if self._check_range:
            self._report_range(cfg)
        return v

    def _project_step(self, cfg: AnyConfiguration, v: np.ndarray, dt: float) -> np.ndarray:
        """``v`` corrected so that its step lands on the hard constraints (problem/projection)."""
        layout = self.layout
        if layout is None:
            return v
        # Only a softening solve may leave its hard rows unmet: check them then.
        softens = self.options.get("on_infeasible") == "soften"
        held = (layout.E, layout.d) if softens else None
        if self._projected_rows[0] != layout.generation:  # the same list while the layout is
            self._projected_rows = (layout.generation, layout.hard_equality_rows())
        blocks = self._projected_rows[1]
        v = self._projector.correct(cfg, v, dt, blocks, layout.lb, layout.ub, held)
        if self.last_result is not None:
            self.last_result.projection = self._projector.report
        return v

    def project(self, configuration: Configuration) -> ProjectionReport | None:
        """Move ``configuration`` onto the hard frame and CoM constraints, in place.

        For a configuration that did not come from integrating this solver's
        velocity (a measured state, another integrator): Gauss–Newton on the
        constraints' rows until each is within the tolerance of its target
        (``e = 0``; up to 10 corrections), never past the ``ConfigurationLimit``
        position limits (a joint already outside stays where it is on that side). Returns the
        report (also in ``last_result.projection`` after a solve), or None when
        no constraint is a frame or CoM task.
        """
        from .problem.layout import ProblemLayout
        from .problem.projection import ConstraintProjector, position_bounds, projectable

        cfg = as_configuration(configuration)
        if not isinstance(cfg, Configuration):
            raise UnsupportedError(
                "Solver.project needs a tq.Configuration (frame and CoM constraints need a "
                "robot model), got a plain joint vector"
            )
        projector = self._projector or ConstraintProjector(ConstraintProjection(), self.eps)
        blocks = ProblemLayout([], self.constraints, [], cfg, 1.0).hard_equality_rows()
        if not any(projectable(task) for task, _, _ in blocks):
            return None
        lower, upper = position_bounds(self.limits, cfg)
        return projector.project(cfg, blocks, lower, upper)

    def _report_range(self, cfg: AnyConfiguration) -> None:
        """Joints outside their position range into ``last_result``; a warning the first time.

        Checked at the first solve (and the first after :meth:`reset`), then at
        every step while some joint is still outside, so that a control loop
        inside its limits pays for the check once.
        """
        outside = [entry for lim in self.limits for entry in lim.outside_range(cfg)]
        self._check_range = bool(outside)
        if self.last_result is not None:
            self.last_result.outside_limits = outside
        if outside and not self._warned_outside:
            self._warned_outside = True
            warnings.warn(
                f"the configuration is outside its joint limits ({'; '.join(outside)}); "
                "the ConfigurationLimit bounds steer it back at the speed the velocity "
                "limits allow. Solver.last_result.outside_limits lists such joints at every "
                "step (this warning is given once per solver)",
                OutsideLimitsWarning,
                stacklevel=_caller_level(),
            )

    def reset(self) -> None:
        """Forget warm starts and remembered velocities (e.g. after a pause).

        The next solve checks the configuration against the joint limits again
        (``last_result.outside_limits``); the warning stays once per solver.
        """
        self.last_velocity = None
        self._check_range = bool(self.limits)
        if self.backend is not None:
            self.backend.reset()
        for limit in self.limits:
            limit.reset()


def _projector_for(setting: Any, constraints: Sequence[Any], eps: float) -> Any:
    """The step's projector, or None (off, or no hard frame or CoM constraint to hold)."""
    from .problem.projection import ConstraintProjector, as_projection, projectable

    settings = as_projection(setting)
    if settings is None or not any(projectable(task) for task in constraints):
        return None
    return ConstraintProjector(settings, eps)


def solve(
    stack: Stack | Sequence,
    configuration: AnyConfiguration | Any,
    dt: float,
    method: str = "lexicographic",
    solver: str | None = None,
    limits: Sequence[Any] | Limit | None = None,
    constraints: Sequence[Any] | BaseTask | None = None,
    eps: float = DEFAULT_EPS,
    damping: float | None = None,
    backend_options: dict[str, Any] | None = None,
    project_constraints: bool | ConstraintProjection = True,
    **options: Any,
) -> np.ndarray:
    """One-shot solve; see :class:`Solver` for the arguments.

    ``dt`` is the control period (s). Returns the joint velocity ``v`` (nv;
    rad/s or m/s, a floating base's first six entries its twist in its own axes).
    The stack comes first, then the configuration (Pink's ``solve_ik`` takes the
    configuration first; that order is refused with this one).
    """
    _check_not_pink_order(stack, "tq.solve", "tq.solve(stack, configuration, dt)")
    return Solver(
        stack,
        method=method,
        solver=solver,
        limits=limits,
        constraints=constraints,
        eps=eps,
        damping=damping,
        backend_options=backend_options,
        project_constraints=project_constraints,
        **options,
    ).solve(configuration, dt)


def _off_couplings(cfg: AnyConfiguration) -> str:
    """Why a robot with coupled mimic joints may be infeasible at ``cfg``, or ``""``."""
    robot = getattr(cfg, "robot", None)
    if robot is None or not getattr(robot, "couplings", ()):
        return ""
    off, joint = robot.coupling_error(cfg.q)
    if off <= 1e-9:
        return ""
    return (
        f"robot {robot.name!r} is {off:.3g} off its mimic couplings (joint {joint!r}); their "
        "hard rows put it back in one step, faster than the velocity limits may allow: "
        "start from robot.q0 or robot.couple(q)"
    )


def _check_not_pink_order(stack: Any, call: str, spelling: str) -> None:
    """Refuse a configuration where the stack goes (Pink's ``solve_ik(configuration, tasks)``)."""
    if isinstance(stack, (Configuration, JointSpaceConfiguration)):
        raise WrongTypeError(
            f"{call} got a configuration where the stack goes: it takes the stack first, "
            f"then the configuration (Pink's solve_ik(configuration, tasks, dt) is the other "
            f"way round). Write {spelling}"
        )


def _check_constraints_not_in_stack(constraints: Sequence[Any], stack: Stack) -> None:
    """A task object is a hard constraint or in a level, not both (nor twice a constraint)."""
    levels = {id(t): level for level in stack for t in level.tasks}
    seen: set[int] = set()
    for task in constraints:
        name = getattr(task, "name", type(task).__name__)
        if id(task) in levels:
            raise StackError(
                f"task {name!r} is both a hard constraint and in {levels[id(task)].label}; "
                "a task object may stand once: keep it in constraints=[...] to hold it "
                "exactly, or in the level to trade it off there"
            )
        if id(task) in seen:
            raise StackError(f"task {name!r} appears twice in constraints=[...]; give it once")
        seen.add(id(task))
