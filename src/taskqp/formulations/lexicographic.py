"""Strict priorities as a cascade of small QPs in the remaining freedom.

Level by level, the velocity is written ``v = v* + Z w`` where ``v*`` realises
the levels above and the orthonormal columns of ``Z`` span the freedom they
leave (de Lasa 2010; OpenSoT's nHQP). For level k with weighted rows ``A, b``:

1. ``M = A Z`` is split by its SVD ``M = U S Vᵀ`` into the p directions with
   ``σ > eps`` (the same truncation as the closed form) and the rest.
2. In the coordinates ``w = V x`` the level's objective is
   ``½‖S_p x_p − U_pᵀ (b − A v*)‖² + ½ μ‖x_n‖²``: a diagonal Hessian.
   If its unconstrained minimiser keeps every hard bound, it is the answer
   (no QP is solved: this is exactly the closed-form recursion's step).
   Otherwise one QP in ``x`` (and the level's inequality slacks) is solved
   subject to every limit, hard constraint and higher inequality level.
3. ``v* ← v* + Z V x``, ``Z ← Z V_n``: the next levels can no longer change
   this level's ``A v`` (its optimum is unique), only use what is left.

Inequality rows ``l ≤ A v ≤ u`` of a level get slacks ``s`` (Kanoun et al.
2011): minimise ``½‖diag(c) s‖²`` with ``l ≤ A v − s ≤ u``; lower levels then
keep ``l + s* ≤ A v ≤ u + s*``. Hard constraints are level 0 and must hold
exactly (else :class:`~taskqp.exceptions.InfeasibleError`, or with
``on_infeasible="soften"`` they become a top soft level). Freedom left after
the last level goes to the minimum-norm velocity, as in the closed form, so
with nothing active the result equals the closed-form recursion.

The small regulariser ``μ`` only acts on directions a level does not
determine, so it never biases the level's own optimum when nothing is active.
"""

from __future__ import annotations

from collections.abc import Hashable, Sequence
from typing import Any, NamedTuple

import numpy as np

from ..backends.qp import QP
from ..configuration import AnyConfiguration
from ..exceptions import InfeasibleError, SolverError, UnsupportedError
from ..problem.hard import HardSet, clip_to_box, row_violation, unit_rows, unit_violation
from ..problem.layout import ProblemLayout, fill_layout
from .cascade_state import CascadeState
from .level_basis import LevelBasis, level_basis
from .level_constraints import constraints_in
from .level_retry import DEFAULT_REGULARIZATION, LevelSolver
from .result import LevelReport, SolveResult
from .spec import FormulationSpec


class _Inequalities(NamedTuple):
    """A level's inequality rows ``lower ≤ A v ≤ upper``, their slacks' costs, a name per row."""

    A: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    cost: np.ndarray
    names: list[str]


#: Absolute slack (in the rows' units) under which a hard constraint counts as held.
HARD_TOLERANCE = 1e-7


def check_on_infeasible(value: str) -> str:
    """``on_infeasible`` is ``"raise"`` or ``"soften"`` (else :class:`UnsupportedError`)."""
    if value not in ("raise", "soften"):
        raise UnsupportedError(f"on_infeasible must be 'raise' or 'soften', got {value!r}")
    return value


class LexicographicQP:
    """The lexicographic formulation, kept by a :class:`~taskqp.Solver`.

    The options below are keyword arguments of ``tq.Solver`` / ``tq.solve``.

    Options:
        fast_path: Skip the QP when the level's closed-form step keeps every
            bound (default True; set False to exercise the backend on every level).
        regularization: ``μ`` on the directions a level leaves free, relative to the
            level's largest σ² (default 1e-10, on every backend: with 0, a first-order
            backend may return any point along a direction nothing constrains, and
            ProxQP was seen to return one 1e17 away, which the levels below inherit).
        on_infeasible: ``"raise"`` (default) or ``"soften"`` — hard constraints
            that cannot hold become a top soft level instead of failing.
        feasibility_tolerance: How far a closed-form step may overshoot a bound
            and still be accepted without a QP (default 0).
        damping: (of the Solver) λ: each level's step inverts σ as σ/(σ² + λ²)
            instead of 1/σ, as ``method="nullspace"`` does with the same damping.
        native_hierarchy: With ``solver="daqp"``, hand the whole hierarchy to
            DAQP's hierarchical mode in one call
            (:class:`~taskqp.formulations.lexicographic_daqp.DaqpHierarchy`).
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
    ) -> None:
        from ..backends import get_backend

        self._native = None
        if native_hierarchy:
            from .lexicographic_daqp import DaqpHierarchy

            self._native = DaqpHierarchy(spec)

        check_on_infeasible(on_infeasible)
        self.spec = spec
        self.backend = get_backend(spec.solver_name, **spec.backend_options)
        self.fast_path = bool(fast_path)
        self.mu = DEFAULT_REGULARIZATION if regularization is None else float(regularization)
        # Damped least squares per level (σ/(σ² + λ²)), as the closed form's damping.
        self._lam2 = float(spec.damping or 0.0) ** 2
        self.on_infeasible = on_infeasible
        self.feas_tol = float(feasibility_tolerance)
        self.last_result: SolveResult | None = None
        #: The rows and bounds of the last step (made at the first solve).
        self.layout: ProblemLayout | None = None
        #: Solves the level QPs, with exact backends standing in (formulations.level_retry).
        self.levels = LevelSolver(self.backend, self.mu)

    # ------------------------------------------------------------------ solve
    def solve(self, configuration: AnyConfiguration, dt: float) -> np.ndarray:
        if self._native is not None:
            v = self._native.solve(configuration, dt)
            self.last_result, self.layout = self._native.last_result, self._native.layout
            return v
        spec = self.spec
        eps = spec.eps
        # Every task writes its own rows (no kernel frame batch): this formulation is
        # the kernel's reference, so its rows come from the tasks' Python methods.
        layout = self.layout = fill_layout(self.layout, spec, configuration, dt, kernel_rows=False)
        hard = layout.hard_set(getattr(configuration, "model", None))
        result = SolveResult(np.zeros(0), self.method, self.backend.name)
        self.levels.start_step()
        state, report = self._hard_level(hard, 0, result)
        if report is not None:
            if not self._hard_held(hard, state.v) and self.on_infeasible == "raise":
                self._raise_infeasible(configuration, dt, hard, report)
            result.levels.append(report)
        for k, level in enumerate(spec.stack):
            rows = layout.level(k)
            A, b = rows.weighted
            # New arrays (the level's bounds outlive this step in the lower levels'
            # constraints), each row divided by its norm and its slack cost multiplied
            # by it: the same level, decided in units of a unit row (see unit_rows).
            Ai, li, ui, norms = unit_rows(rows.Ai, rows.lower, rows.upper)
            ineq = _Inequalities(Ai, li, ui, rows.cost * norms, rows.inequality_names)
            report = self._step(state, A, b, ineq, eps, level.index, level.label, result)
            result.levels.append(report)
        self._minimum_norm(state, result)
        v = state.v
        if result.qp_calls:
            # What ensure_holds accepts of a side is put on it: to a side of 1e-9, the
            # backend's absolute tolerance is a lot (see clip_to_box).
            clip_to_box(v, hard.lb, hard.ub, max(1e-9, 10 * self.backend.tolerance))
        if result.qp_calls or self.feas_tol > 0.0:
            # Without a QP every step was accepted only if it kept every bound exactly.
            hard.ensure_holds(v, self.backend)
        result.v = v.copy()
        for report in result.levels:  # the caller owns `v` and may change it in place
            report.evaluate_at(result.v)
        result.hard, result.active_tolerance = hard, max(1e-9, self.backend.tolerance)
        if self.levels.taken_over:
            result.fallback = "; ".join(self.levels.taken_over)
        self.last_result = result
        return v

    def _hard_level(
        self, hard: HardSet, slot: Hashable, result: SolveResult
    ) -> tuple[CascadeState, LevelReport | None]:
        """Level 0: the hard constraints solved like a level within the box (None if none).

        Its inequality rows enter as a level with slacks, so that whether they
        can hold shows in the report instead of as a solver failure.
        """
        state = CascadeState(hard.nv, hard.box_only())
        if not (hard.E.shape[0] or hard.C.shape[0]):
            return state, None
        m = hard.C.shape[0]
        # Rows divided by their norms (the same constraints): the level split's truncation
        # at eps then never drops a hard equality because its task wrote it small. A zero
        # equality row with d = 0 holds everywhere and is left out. Softened hard rows are
        # a top soft level instead: least squares in their own units, as written.
        if self.on_infeasible == "raise":
            E, d, _, _ = unit_rows(hard.E, hard.d, hard.d)
        else:
            E, d = hard.E, hard.d
        keep = np.any(E != 0.0, axis=1) | (d != 0.0)
        C, l, u, norms = unit_rows(hard.C, hard.l, hard.u)
        ineq = _Inequalities(C, l, u, norms, ["constraints"] * m)
        report = self._step(
            state, E[keep], d[keep], ineq, self.spec.eps, slot, "constraints", result
        )
        if hard.E.shape[0]:
            report.defer_residual(hard.E, hard.d, state.v)  # in the rows' own units
        return state, report

    def constraints_hold(
        self, configuration: AnyConfiguration, dt: float, constraints: Sequence[Any]
    ) -> bool:
        """Whether ``constraints`` (some of the spec's) can hold within its limits alone.

        Solves the hard level of those constraints only, as :meth:`solve` does for
        all of them; what :func:`~taskqp.formulations.diagnose.conflicting_constraints`
        asks of subsets to name the culprits of an infeasible step.
        """
        layout = ProblemLayout((), list(constraints), self.spec.limits, configuration, dt, False)
        layout.fill(configuration, dt)
        hard = layout.hard_set(getattr(configuration, "model", None))
        try:
            state, report = self._hard_level(hard, "diagnose", SolveResult(hard.lb, "", ""))
        except (InfeasibleError, SolverError):
            return False
        return report is None or self._hard_held(hard, state.v)

    def _hard_held(self, hard: HardSet, v: np.ndarray) -> bool:
        """The hard rows hold at ``v`` within :meth:`_hard_tolerance`.

        Per unit row norm, so that a row written 1e9 times larger is not broken by its
        rounding; a row of norm below 1 in its own units, so that a collision row of a
        pair the joints barely move is not broken by 1e-9 m/s
        (:func:`~taskqp.problem.hard.unit_violation`).
        """
        held = self._hard_tolerance()
        if hard.E.shape[0] and unit_violation(hard.E, hard.d, hard.d, v) > held:
            return False
        return unit_violation(hard.C, hard.l, hard.u, v) <= held

    # -------------------------------------------------------------- one level
    def _step(
        self,
        state: CascadeState,
        A: np.ndarray,
        b: np.ndarray,
        ineq: _Inequalities,
        eps: float,
        slot: Hashable,
        label: str,
        result: SolveResult,
    ) -> LevelReport:
        report = LevelReport(label)
        r = state.freedom
        Ai, li, ui, ci, names = ineq
        mi = Ai.shape[0]
        if A.shape[0] and r:
            Z = state.Z
            split = level_basis(A if Z is None else A @ Z, b - A @ state.v, Z, eps, self._lam2)
        else:
            split = LevelBasis(state.basis(), 0, np.zeros(0), np.zeros(0), np.zeros(0), 1.0)
        B, p, x_p = split.B, split.p, split.t_p  # B: n x r orthonormal, this level's p first
        report.rank = p
        v_try = state.v + B[:, :p] @ x_p
        accepted = False
        if self.fast_path:
            over = state.hard.inequality_violation(v_try)
            if mi:
                over = max(over, row_violation(Ai @ v_try, li, ui))
            accepted = over <= self.feas_tol
        if accepted:
            state.v = v_try
            slack = np.zeros(mi)
        elif r == 0:
            slack = _violation(Ai @ state.v, li, ui) if mi else np.zeros(0)
        else:
            x, slack = self._level_qp(state, split, Ai, li, ui, ci, slot, report)
            result.qp_calls += 1
            state.v = state.v + B @ x
            state.rounding = max(state.rounding, state.hard.inequality_violation(state.v))
        if mi:
            finite_lo, finite_hi = np.isfinite(li), np.isfinite(ui)
            pad = 1e-10 * (1.0 + np.abs(slack))
            lo = np.where(finite_lo, li + slack - pad, -np.inf)
            hi = np.where(finite_hi, ui + slack + pad, np.inf)
            state.hard.add_inequality(Ai, lo, hi, names)
            report.slack = float(np.linalg.norm(ci * slack))
        state.Z = B[:, p:]
        report.freedom = state.freedom
        if A.shape[0]:
            report.defer_residual(A, b, state.v)  # the cascade replaces state.v, never edits it
        return report

    def _level_qp(
        self,
        state: CascadeState,
        split: LevelBasis,
        Ai: np.ndarray,
        li: np.ndarray,
        ui: np.ndarray,
        ci: np.ndarray,
        slot: Hashable,
        report: LevelReport,
    ) -> tuple[np.ndarray, np.ndarray]:
        report.used_qp = True
        B, p = split.B, split.p
        r = B.shape[1]
        mi = Ai.shape[0]
        n = r + mi
        mu = self.mu * max(split.scale, 1.0)
        H = np.zeros((n, n))
        H.flat[:: n + 1] = mu
        H.flat[: p * (n + 1) : n + 1] = split.h_p
        if mi:
            H.flat[r * (n + 1) :: n + 1] = np.maximum(ci**2, mu)
        g = np.zeros(n)
        g[:p] = split.g_p
        qp = QP(H, g)
        qp.C, qp.l, qp.u = constraints_in(state, B, self.backend.tolerance, Ai, li, ui)
        level = slot if isinstance(slot, int) else None
        # x = 0 with the slacks the level's rows need at v* keeps every side.
        known = np.zeros(n)
        if mi:
            known[r:] = _violation(Ai @ state.v, li, ui)
        # The hard level's known slacks are the violation at v*: kept, they would read as
        # a conflict that no solve established.
        may_keep = report.label != "constraints" or not np.any(known[r:])
        x = self.levels.solve(qp, ("lex", slot), level, known, state, may_keep)
        if self.levels.kept_known:
            report.unsolved = True
        return x[:r], x[r:]

    # ------------------------------------------------------------ the rest
    def _minimum_norm(self, state: CascadeState, result: SolveResult) -> None:
        """Spend the leftover freedom on the smallest velocity (as the closed form does)."""
        r = state.freedom
        if r == 0:
            return
        Z = state.basis()
        w = -(Z.T @ state.v)
        v_try = state.v + Z @ w
        if self.fast_path and state.hard.inequality_violation(v_try) <= self.feas_tol:
            state.v = v_try
            return
        qp = QP(np.eye(r), Z.T @ state.v)
        qp.C, qp.l, qp.u = constraints_in(state, Z, self.backend.tolerance)
        x = self.levels.solve(qp, ("lex", "final"), None, np.zeros(r), state)
        state.v = state.v + Z @ x
        result.qp_calls += 1

    def _hard_tolerance(self) -> float:
        """Residual under which the hard level counts as held (looser for first-order backends)."""
        if self.backend.exact:
            return HARD_TOLERANCE
        return max(HARD_TOLERANCE, 1e3 * self.backend.tolerance)

    def _raise_infeasible(
        self, configuration: AnyConfiguration, dt: float, hard: HardSet, report: LevelReport
    ) -> None:
        from .diagnose import conflicting_constraints

        names = conflicting_constraints(self, configuration, dt)
        detail = ", ".join(names) if names else "the constraints together"
        raise InfeasibleError(
            f"hard constraints cannot all hold within the limits (residual "
            f"{report.residual:.3g}, slack {report.slack:.3g}); conflicting: {detail}. Relax "
            "them, widen the limits, or pass on_infeasible='soften' to make them a top "
            "soft level",
            backend=self.backend.name,
            status="infeasible",
            level=0,
            conflicting=names,
        )


def _violation(Av: np.ndarray, l: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Signed slack ``s`` with ``l ≤ Av − s ≤ u`` of least magnitude."""
    return np.where(Av > u, Av - u, np.where(Av < l, Av - l, 0.0))
