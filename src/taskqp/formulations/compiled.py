"""The lexicographic and weighted formulations stepped by the compiled kernel.

The stack is laid out once (:class:`~taskqp.problem.ProblemLayout`); each step
the tasks fill their blocks and one call into the kernel runs the whole
cascade (or the weighted QP) — level splits, closed-form steps, level QPs by
the kernel's dual active-set method — and returns the velocity with its
per-level report. The readable Python formulations
(:mod:`~taskqp.formulations.lexicographic`, :mod:`~taskqp.formulations.weighted`)
are the reference the tests hold the kernel to.

A step the kernel cannot finish (a level QP it could not solve, a velocity
past a bound beyond its tolerance, hard constraints that cannot hold) is
solved again by the Python reference on DAQP: its answer, or its error with
the conflicting constraints named, is what the caller gets, and
``last_result.fallback`` says so.
"""

from __future__ import annotations

from functools import partial
from typing import Any

import numpy as np

from .. import kernel
from ..backends.registry import DEFAULT_BACKEND
from ..configuration import AnyConfiguration
from ..exceptions import UnsupportedError
from ..problem.hard import unit_violation
from ..problem.layout import ProblemLayout, fill_layout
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

    def __init__(self, spec: FormulationSpec) -> None:
        self.spec = spec
        self.backend = _KernelBackendInfo()
        self.layout: ProblemLayout | None = None
        self.last_result: SolveResult | None = None
        self._reference: Any = None
        self._bound = 0  # layout generation the kernel's buffers belong to
        self._v = np.zeros(0)
        #: Steps the Python reference had to solve (see the module docstring).
        self.fallback_steps = 0

    def _fill(self, configuration: AnyConfiguration, dt: float) -> ProblemLayout:
        layout = self.layout = fill_layout(self.layout, self.spec, configuration, dt)
        if layout.generation != self._bound:
            self._v = np.zeros(layout.nv)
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
        result.hard = layout.hard_set(getattr(configuration, "model", None))
        result.active_tolerance = KERNEL_TOLERANCE
        self.last_result = result


class CompiledLexicographic(_Compiled):
    """``method="lexicographic"`` on the kernel (options as :class:`LexicographicQP`'s)."""

    method = "lexicographic"

    def __init__(
        self,
        spec: FormulationSpec,
        fast_path: bool = True,
        regularization: float | None = None,
        on_infeasible: str = "raise",
        feasibility_tolerance: float = 0.0,
        native_hierarchy: bool = False,
    ) -> None:
        super().__init__(spec)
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
        self._cascade = kernel.module().Cascade(
            eps=float(spec.eps),
            lam2=lam * lam,
            mu=mu,
            feasibility_tolerance=self.feas_tol,
            tolerance=KERNEL_TOLERANCE,
            fast_path=bool(fast_path),
            # Softened hard rows are a top soft level: least squares in their own units.
            equilibrate_equalities=on_infeasible == "raise",
        )

    def _make_reference(self) -> Any:
        from .lexicographic import LexicographicQP

        return LexicographicQP(self.spec.on_backend(FALLBACK_BACKEND), **self._options)

    def _bind(self, layout: ProblemLayout) -> None:
        self._stats = np.zeros((len(layout.labels), 5))
        self._slacks = np.zeros(layout.C.shape[0] + layout.Ai.shape[0])
        self._cascade.bind(*layout.kernel_buffers(), self._v, self._stats, self._slacks)

    def solve(self, configuration: AnyConfiguration, dt: float) -> np.ndarray:
        layout = self._fill(configuration, dt)
        status, failed, qp_calls, violation = self._cascade.solve()
        if failed >= 0:
            name = kernel.module().status_name(status)
            return self._fall_back(configuration, dt, f"kernel level QP: {name}")
        stats = self._stats
        held = not layout.has_hard_rows or _hard_rows_hold(layout, self._v)
        if not held and self.on_infeasible == "raise":
            # The reference names the conflicting constraints in its error.
            return self._fall_back(configuration, dt, "hard constraints")
        v = self._v.copy()
        if qp_calls or self.feas_tol > 0.0:
            scale = 1.0 + float(np.max(np.abs(v), initial=0.0))
            if violation > 10 * KERNEL_TOLERANCE * scale:
                return self._fall_back(configuration, dt, f"bound broken by {violation:.3g}")
        result = SolveResult(v.copy(), self.method, kernel.NAME, qp_calls=qp_calls)
        # The bound Cascade fails a level it cannot solve (keep_known_on_failure is off in
        # cpp/kernel): such a step went to the Python reference above, which keeps the
        # known point last (formulations/level_retry.py). _reports reads the column anyway.
        result.defer_levels(partial(_reports, layout.labels, stats.copy()))
        self._finish(result, layout, configuration)
        return v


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
    """``method="weighted"`` on the kernel (options as :class:`WeightedQP`'s)."""

    method = "weighted"

    def __init__(self, spec: FormulationSpec, fast_path: bool = True) -> None:
        super().__init__(spec)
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
        self._weighted.bind(*layout.kernel_buffers(), self._v, self._residuals)

    def solve(self, configuration: AnyConfiguration, dt: float) -> np.ndarray:
        layout = self._fill(configuration, dt)
        status, used_qp, violation, eq_violation = self._weighted.solve()
        v = self._v.copy()
        if status != 0:
            name = kernel.module().status_name(status)
            return self._fall_back(configuration, dt, f"kernel QP: {name}")
        if used_qp:
            scale = 1.0 + float(np.max(np.abs(v), initial=0.0))
            tol = 10 * KERNEL_TOLERANCE
            if violation > tol * scale or eq_violation > max(tol, 1e-7) * scale:
                return self._fall_back(configuration, dt, "bound broken")
        result = SolveResult(v.copy(), self.method, kernel.NAME, qp_calls=int(used_qp))
        labels = layout.labels[-layout.levels :]  # the stack's (no hard level here)
        result.defer_levels(partial(_residual_reports, labels, self._residuals.copy(), used_qp))
        self._finish(result, layout, configuration)
        return v
