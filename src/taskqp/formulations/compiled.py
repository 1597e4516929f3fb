"""The lexicographic and weighted formulations stepped by the compiled kernel.

The stack is laid out once (:class:`~taskqp.problem.ProblemLayout`); each step
the tasks fill their blocks and one call into the kernel runs the whole
cascade (or the weighted QP) — level splits, closed-form steps, level QPs by
the kernel's dual active-set method — and returns the velocity with its
per-level report. The readable Python formulations
(:mod:`~taskqp.formulations.lexicographic`, :mod:`~taskqp.formulations.weighted`)
are the reference the tests hold the kernel to.

With the one-call step (``taskqp._step``, :mod:`taskqp.kernel.step`) and a
robot model, the layout's built-in blocks and its box are written in C++ too,
from the step's own kinematics, and the whole step is one call
(:mod:`taskqp.problem.step_plan`); a stack with custom tasks makes two, with
Python filling its blocks in between.

A step the kernel cannot finish (a level QP it could not solve, a velocity
past a bound beyond its tolerance, hard constraints that cannot hold) is
solved again by the Python reference on DAQP: its answer, or its error with
the conflicting constraints named, is what the caller gets, and
``last_result.fallback`` says so.
"""

from __future__ import annotations

from functools import partial
from typing import Any, cast

import numpy as np

from .. import kernel
from ..backends.registry import DEFAULT_BACKEND
from ..configuration import AnyConfiguration, Configuration
from ..exceptions import UnsupportedError
from ..kernel import step as step_kernel
from ..problem.hard import unit_violation
from ..problem.layout import ProblemLayout, _LayoutChangedError, fill_layout
from ..problem.step_plan import StepPlan, hard_set_of_step
from .lexicographic import HARD_TOLERANCE, check_on_infeasible
from .result import LevelReport, SolveResult
from .spec import FormulationSpec
from .weighted import DEFAULT_DAMPING

#: What the kernel promises on bounds and hard rows (its QP is exact to rounding).
KERNEL_TOLERANCE = 1e-9

#: Exact Python backend that re-solves a step the kernel could not finish: the
#: Python formulations' default (daqp).
FALLBACK_BACKEND = DEFAULT_BACKEND


class _KernelBackendInfo:
    """What reports and checks read of a backend (the kernel is not a Python backend)."""

    name = kernel.NAME
    exact = True
    tolerance = KERNEL_TOLERANCE

    def reset(self) -> None:
        """The kernel keeps no warm start between steps."""


class _Compiled:
    """Shared by both compiled formulations: the layout, the fallback, the result."""

    method = ""

    def __init__(self, spec: FormulationSpec, one_call: bool = True) -> None:
        self.spec = spec
        self.backend = _KernelBackendInfo()
        self.layout: ProblemLayout | None = None
        self.last_result: SolveResult | None = None
        self._reference: Any = None
        self._bound = 0  # layout generation the kernel's buffers belong to
        self._v = np.zeros(0)
        #: Steps the Python reference had to solve (see the module docstring).
        self.fallback_steps = 0
        #: The one-call step's plan of the current layout (None: the kernel from Python).
        self.plan: StepPlan | None = None
        #: False: the kernel is called from Python even when the one-call step is there.
        self.one_call = bool(one_call)
        self._one_call: bool | None = None  # decided at the first solve
        self._box_from_step = False  # the last step's box was the one-call step's

    def _steps_in_one_call(self, configuration: AnyConfiguration) -> bool:
        if self._one_call is None:
            self._one_call = self.one_call and step_kernel.available()
            if not self.one_call:
                return False
            if not self._one_call and isinstance(configuration, Configuration):
                step_kernel.warn_unavailable()
        return (
            self._one_call
            and isinstance(configuration, Configuration)
            and step_kernel.copies(configuration.model)
        )

    def _fill(self, configuration: AnyConfiguration, dt: float) -> tuple[ProblemLayout, Any]:
        """The layout filled at ``configuration``; with the one-call step, also solved.

        Returns the layout and the solve's outcome tuple when the step solved in the
        same call (else None: the caller solves the bound buffers, :meth:`_solve`).
        """
        if self._steps_in_one_call(configuration):
            return self._fill_in_one_call(cast(Configuration, configuration), dt)
        layout = self.layout = fill_layout(self.layout, self.spec, configuration, dt)
        if layout.generation != self._bound:
            self._v = np.zeros(layout.nv)
            self.plan = None
            self._bind(layout)
            self._bound = layout.generation
        return layout, None

    def _planned(self, configuration: Configuration, dt: float) -> tuple[ProblemLayout, StepPlan]:
        """The layout and its step plan, both made first if the configuration needs it."""
        layout = self.layout
        if layout is None or not layout.fits(configuration) or self.plan is None:
            # Compiled (and filled) by Python, which learns the shapes; the step then
            # writes its blocks again, so that every step's rows come from the same code.
            layout = self.layout = fill_layout(layout, self.spec, configuration, dt, False)
            self._rebind(layout, configuration)
        return layout, cast(StepPlan, self.plan)

    def _fill_in_one_call(
        self, configuration: Configuration, dt: float
    ) -> tuple[ProblemLayout, Any]:
        self._box_from_step = False
        layout, plan = self._planned(configuration, dt)
        try:
            plan.sync(configuration, dt)
        except _LayoutChangedError:
            layout = ProblemLayout(
                self.spec.stack, self.spec.constraints, self.spec.limits, configuration, dt, False
            )
            layout.fill(configuration, dt)
            self.layout = layout
            return self._rebind(layout, configuration), None
        q = configuration._q
        outcome = None
        if plan.mixed:
            finite = plan.step.prepare(q, dt)
            if not finite:
                layout.fill(configuration, dt)  # names the task (NonFiniteError)
            elif layout.fill_unclaimed(configuration, dt):
                return self._rebind(layout, configuration), None
        else:
            finite, outcome = plan.step.run(q, dt)
            if not finite:
                layout.fill(configuration, dt)  # names the task (NonFiniteError)
                outcome = None
        self._box_from_step = finite and plan.owns_box
        return layout, outcome

    def step_for_loop(self, configuration: Configuration, dt: float) -> Any:
        """The one-call step bound and synced at ``configuration``, for a loop that steps it
        alone (:mod:`taskqp.ik.kernel_loop`), or None when a step needs Python.

        None: no one-call step, a task or limit Python fills (a mixed plan, a custom
        limit, an acceleration limit's remembered velocity), or hard rows (their check
        and projection are Python's). Targets, gains and costs are read here, once: the
        loop must not change them.
        """
        if not self._steps_in_one_call(configuration):
            return None
        layout, plan = self._planned(configuration, dt)
        try:
            plan.sync(configuration, dt)
        except _LayoutChangedError:
            self.plan = None  # the next Python solve compiles it again
            return None
        if plan.mixed or not plan.owns_box or plan.has_acceleration or layout.has_hard_rows:
            return None
        return plan.step

    def _rebind(self, layout: ProblemLayout, configuration: Configuration) -> ProblemLayout:
        """Bind the one-call step to a layout just compiled (and filled by Python)."""
        self._v = np.zeros(layout.nv)
        robot = step_kernel.robot_of(configuration.model)
        self.plan = StepPlan(layout, configuration, step_kernel.module(), robot)
        self._bind(layout)
        self._bound = layout.generation
        return layout

    def _bind(self, layout: ProblemLayout) -> None:
        raise NotImplementedError

    def _fall_back(self, configuration: AnyConfiguration, dt: float, why: str) -> np.ndarray:
        """Solve this step with the Python reference on an exact backend (see the docstring)."""
        if self._reference is None:
            self._reference = self._make_reference()
        self.fallback_steps += 1
        v = self._reference.solve(configuration, dt)
        self.last_result = self._reference.last_result
        if self.last_result is not None:
            self.last_result.fallback = f"{FALLBACK_BACKEND} ({why})"
        return v

    def _make_reference(self) -> Any:
        raise NotImplementedError

    def _finish(self, result: SolveResult, layout: ProblemLayout, configuration: Any) -> None:
        model = getattr(configuration, "model", None)
        plan = self.plan
        if plan is None:
            result.hard = layout.hard_set(model)
        else:  # made when read, from copies of this step's buffers
            sources = plan.sources() if self._box_from_step else None
            names = (layout.eq_names, layout.ineq_names)
            snapshot = layout.hard_snapshot()
            make = partial(
                hard_set_of_step, snapshot, sources, layout.box, layout.limits, names, model
            )
            result.defer_hard(make)
        result.active_tolerance = KERNEL_TOLERANCE
        self.last_result = result


class CompiledLexicographic(_Compiled):
    """``method="lexicographic"`` on the kernel (options as :class:`LexicographicQP`'s).

    ``one_call=False`` calls the kernel from Python even where the one-call step
    could run the whole step (the path of an install without ``taskqp._step``).
    """

    method = "lexicographic"

    def __init__(
        self,
        spec: FormulationSpec,
        fast_path: bool = True,
        regularization: float | None = None,
        on_infeasible: str = "raise",
        feasibility_tolerance: float = 0.0,
        native_hierarchy: bool = False,
        one_call: bool = True,
    ) -> None:
        super().__init__(spec, one_call)
        if native_hierarchy:
            raise UnsupportedError(
                "native_hierarchy=True is DAQP's own hierarchy: pass solver='daqp' with it"
            )
        self.on_infeasible = check_on_infeasible(on_infeasible)
        self._options: dict[str, Any] = {
            "fast_path": bool(fast_path),
            "regularization": regularization,
            "on_infeasible": on_infeasible,
            "feasibility_tolerance": float(feasibility_tolerance),
        }
        mu = 1e-10 if regularization is None else float(regularization)
        lam = float(spec.damping or 0.0)
        self.feas_tol = float(feasibility_tolerance)
        #: (eps, λ², μ, feasibility tolerance, tolerance, fast path, equilibrate hard
        #: equalities): the kernel's and the step's. Softened hard rows are a top soft
        #: level, least squares in their own units, so they are not equilibrated.
        self._settings = (
            float(spec.eps),
            lam * lam,
            mu,
            self.feas_tol,
            KERNEL_TOLERANCE,
            bool(fast_path),
            on_infeasible == "raise",
        )
        self._cascade = kernel.module().Cascade(*self._settings)

    def _make_reference(self) -> Any:
        from .lexicographic import LexicographicQP

        return LexicographicQP(self.spec.on_backend(FALLBACK_BACKEND), **self._options)

    def _bind(self, layout: ProblemLayout) -> None:
        self._stats = np.zeros((len(layout.labels), 5))
        self._slacks = np.zeros(layout.C.shape[0] + layout.Ai.shape[0])
        if self.plan is not None:
            self.plan.step.cascade(
                *self._settings, *layout.kernel_buffers(), self._v, self._stats, self._slacks
            )
        else:
            self._cascade.bind(*layout.kernel_buffers(), self._v, self._stats, self._slacks)

    def solve(self, configuration: AnyConfiguration, dt: float) -> np.ndarray:
        layout, outcome = self._fill(configuration, dt)
        if outcome is None:
            outcome = self._cascade.solve() if self.plan is None else self.plan.step.solve()
        # The one-call step also measures the hard rows at its answer (cpp/step/hard_check).
        status, failed, qp_calls, violation, *measured = outcome
        if failed >= 0:
            name = kernel.module().status_name(status)
            return self._fall_back(configuration, dt, f"kernel level QP: {name}")
        stats = self._stats
        if not layout.has_hard_rows:
            held = True
        elif measured:
            held = measured[0] <= HARD_TOLERANCE
        else:
            held = _hard_rows_hold(layout, self._v)
        if not held and self.on_infeasible == "raise":
            # The reference names the conflicting constraints in its error.
            return self._fall_back(configuration, dt, "hard constraints")
        v = self._v.copy()
        if (qp_calls or self.feas_tol > 0.0) and _broken(violation, 10 * KERNEL_TOLERANCE, v):
            return self._fall_back(configuration, dt, f"bound broken by {violation:.3g}")
        result = SolveResult(v.copy(), self.method, kernel.NAME, qp_calls=qp_calls)
        # The bound Cascade fails a level it cannot solve (keep_known_on_failure is off in
        # cpp/kernel): such a step went to the Python reference above, which keeps the
        # known point last (formulations/level_retry.py). _reports reads the column anyway.
        result.defer_levels(partial(_reports, layout.labels, stats.copy()))
        self._finish(result, layout, configuration)
        return v


def _broken(violation: float, tolerance: float, v: np.ndarray) -> bool:
    """True if ``violation`` exceeds ``tolerance · (1 + max |v|)``; ``max |v|`` is found only
    when the violation is past the tolerance itself (most steps' is at rounding level)."""
    if violation <= tolerance:
        return False
    return violation > tolerance * (1.0 + float(np.max(np.abs(v), initial=0.0)))


#: The kernel's QP column of a level whose QP failed while the answer above kept everything.
_UNSOLVED = 2.0


def _hard_rows_hold(layout: ProblemLayout, v: np.ndarray) -> bool:
    """The hard rows hold at ``v`` within HARD_TOLERANCE, as
    :meth:`LexicographicQP._hard_held` measures them (:func:`unit_violation`).
    """
    if layout.E.shape[0] and unit_violation(layout.E, layout.d, layout.d, v) > HARD_TOLERANCE:
        return False
    return unit_violation(layout.C, layout.l, layout.u, v) <= HARD_TOLERANCE


def _reports(labels: list[str], stats: np.ndarray) -> list[LevelReport]:
    """Level reports from the kernel's per-level figures (rank, freedom, QP, residual, slack)."""
    reports = []
    for label, (rank, freedom, used_qp, residual, slack) in zip(
        labels, stats.tolist(), strict=True
    ):
        report = LevelReport(label, residual, slack, int(rank), int(freedom), used_qp > 0.0)
        report.unsolved = used_qp == _UNSOLVED
        reports.append(report)
    return reports


def _residual_reports(labels: list[str], residuals: np.ndarray, used_qp: bool) -> list[LevelReport]:
    return [
        LevelReport(label, residual, used_qp=used_qp)
        for label, residual in zip(labels, residuals.tolist(), strict=True)
    ]


class CompiledWeighted(_Compiled):
    """``method="weighted"`` on the kernel (options as :class:`WeightedQP`'s, and ``one_call``
    as :class:`CompiledLexicographic`'s)."""

    method = "weighted"

    def __init__(
        self, spec: FormulationSpec, fast_path: bool = True, one_call: bool = True
    ) -> None:
        super().__init__(spec, one_call)
        self.fast_path = bool(fast_path)
        lam = spec.damping
        self.damping = DEFAULT_DAMPING if lam is None else float(lam)
        self._weighted = kernel.module().Weighted(
            damping=self.damping, tolerance=KERNEL_TOLERANCE, fast_path=self.fast_path
        )

    def _make_reference(self) -> Any:
        from .weighted import WeightedQP

        return WeightedQP(self.spec.on_backend(FALLBACK_BACKEND), fast_path=self.fast_path)

    def _bind(self, layout: ProblemLayout) -> None:
        self._residuals = np.zeros(layout.levels)
        self._labels = layout.labels[-layout.levels :]  # the stack's (no hard level here)
        if self.plan is not None:
            self.plan.step.weighted(
                self.damping,
                KERNEL_TOLERANCE,
                self.fast_path,
                *layout.kernel_buffers(),
                self._v,
                self._residuals,
            )
        else:
            self._weighted.bind(*layout.kernel_buffers(), self._v, self._residuals)

    def solve(self, configuration: AnyConfiguration, dt: float) -> np.ndarray:
        layout, outcome = self._fill(configuration, dt)
        if outcome is None:
            outcome = self._weighted.solve() if self.plan is None else self.plan.step.solve()
        status, used_qp, violation, eq_violation = outcome
        v = self._v.copy()
        if status != 0:
            name = kernel.module().status_name(status)
            return self._fall_back(configuration, dt, f"kernel QP: {name}")
        if used_qp:
            tol = 10 * KERNEL_TOLERANCE
            if _broken(violation, tol, v) or _broken(eq_violation, max(tol, 1e-7), v):
                return self._fall_back(configuration, dt, "bound broken")
        result = SolveResult(v.copy(), self.method, kernel.NAME, qp_calls=int(used_qp))
        result.defer_levels(
            partial(_residual_reports, self._labels, self._residuals.copy(), used_qp)
        )
        self._finish(result, layout, configuration)
        return v
