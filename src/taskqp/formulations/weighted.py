"""Every task in one QP, combined by its costs.

    minimise  ½ Σᵢ ‖diag(cᵢ)(Aᵢ v − bᵢ)‖² + ½ λ ‖v‖² + ½ Σⱼ ‖diag(cⱼ) sⱼ‖²
    subject to limits, hard constraints, and lⱼ ≤ Aⱼ v − sⱼ ≤ uⱼ for inequality tasks

With nothing active the minimiser is the weighted least-squares solution
``v = (Σ AᵢᵀWᵢAᵢ + λI)⁻¹ Σ AᵢᵀWᵢbᵢ`` with ``Wᵢ = diag(cᵢ²)``; when it keeps every
bound it is returned directly (``fast_path``), else the backend solves the QP.
Priority levels are ignored: every task counts by its cost alone.
"""

from __future__ import annotations

from itertools import pairwise

import numpy as np

from .._lapack import lapack
from ..backends.backend import trusted_kwargs as _trusted
from ..backends.qp import QP
from ..configuration import AnyConfiguration
from ..exceptions import InfeasibleError, SolverError
from ..problem.hard import HardSet, clip_to_box, row_violation, unit_rows
from ..problem.layout import ProblemLayout, fill_layout
from .diagnose import constraint_labels
from .result import LevelReport, SolveResult
from .spec import FormulationSpec

#: Default λ of the ``½ λ‖v‖²`` regulariser (keeps the QP strictly convex).
DEFAULT_DAMPING = 1e-9


class WeightedQP:
    """The weighted formulation, kept by a :class:`~taskqp.Solver`.

    Options:
        fast_path: Return the closed-form minimiser when it keeps every bound (default True).
            It is tried when the previous answer touched no bound (the QP would
            only find the same unique minimiser again).
    """

    method = "weighted"

    def __init__(self, spec: FormulationSpec, fast_path: bool = True) -> None:
        from ..backends import get_backend

        self.spec = spec
        self.backend = get_backend(spec.solver_name, **spec.backend_options)
        self.fast_path = bool(fast_path)
        self._try_closed_form = self.fast_path
        self._unsolved = False  # this step's QP was solved by no backend (see _solve_robustly)
        #: The rows and bounds of the last step (made at the first solve).
        self.layout: ProblemLayout | None = None
        self.last_result: SolveResult | None = None

    @property
    def damping(self) -> float:
        lam = self.spec.damping
        return DEFAULT_DAMPING if lam is None else float(lam)

    def solve(self, configuration: AnyConfiguration, dt: float) -> np.ndarray:
        nv = configuration.nv
        spec = self.spec
        # Every task writes its own rows (no kernel frame batch): this formulation is
        # the kernel's reference, so its rows come from the tasks' Python methods.
        layout = self.layout = fill_layout(self.layout, spec, configuration, dt, kernel_rows=False)
        hard = layout.hard_set(getattr(configuration, "model", None))
        A, b = layout.A * layout.weights[:, None], layout.b * layout.weights
        H, g = self._objective(A, b, nv)
        result = SolveResult(np.zeros(0), self.method, self.backend.name)
        v = self._closed_form_within(H, g, hard, layout) if self._try_closed_form else None
        if v is None:
            v = self._solve_robustly(H, g, A, b, hard, layout, result)
            result.qp_calls = 1
            clip_to_box(v, hard.lb, hard.ub, max(1e-9, 10 * self.backend.tolerance))
            # The closed form was accepted only if it kept every bound (and equality) exactly.
            hard.ensure_holds(v, self.backend, equalities=True)
        if self.fast_path:
            # The QP's minimiser is unique, so the closed form is only a shortcut to it:
            # worth trying next step unless this answer presses on a bound or a row.
            self._try_closed_form = result.qp_calls == 0 or not hard.touches(
                v, max(1e-9, self.backend.tolerance)
            )
        result.v = v.copy()
        offsets = pairwise(layout.eq_offsets.tolist())
        unsolved, self._unsolved = self._unsolved, False
        for level, (i, j) in zip(spec.stack, offsets, strict=True):
            report = LevelReport(level.label, used_qp=result.qp_calls > 0)
            report.unsolved = unsolved
            report.defer_residual(A[i:j], b[i:j], result.v)
            result.levels.append(report)
        result.hard, result.active_tolerance = hard, max(1e-9, self.backend.tolerance)
        self.last_result = result
        return v

    def _objective(self, A: np.ndarray, b: np.ndarray, nv: int) -> tuple[np.ndarray, np.ndarray]:
        """``(H, g)`` of ``½ vᵀHv + gᵀv``: the weighted rows ``A, b`` and the damping λ."""
        H = A.T @ A
        H.flat[:: nv + 1] += self.damping
        return H, -(A.T @ b)

    def _closed_form_within(
        self, H: np.ndarray, g: np.ndarray, hard: HardSet, layout: ProblemLayout
    ) -> np.ndarray | None:
        """The closed-form minimiser if it keeps every bound and inequality row, else None."""
        v = self._closed_form(H, g, hard)
        if v is None:
            return None
        over = max(
            hard.inequality_violation(v), row_violation(layout.Ai @ v, layout.lower, layout.upper)
        )
        return None if over > 0.0 else v

    def _solve_robustly(
        self,
        H: np.ndarray,
        g: np.ndarray,
        A: np.ndarray,
        b: np.ndarray,
        hard: HardSet,
        layout: ProblemLayout,
        result: SolveResult,
    ) -> np.ndarray:
        """The QP's ``v``: on the backend; else on the kernel's weighted QP; else the same
        QP in residual form, on the backend then the other exact ones; else ``v = 0`` when
        it keeps every limit and hard row.

        Rows of very different scales (1e9 beside 1e-9) make ``H = AᵀA + λI`` too
        ill-conditioned for any solver. The residual form (:meth:`_residual_qp`) has
        the same minimiser and a diagonal Hessian. ``v = 0`` is returned only when no
        solver found an answer and no real conflict stands in the way; ``last_result``
        says so (``fallback``, and every level's report ``unsolved``).
        """
        nv = H.shape[0]
        try:
            return self._solve_qp(self._slack_qp(H, g, hard, layout))[:nv]
        except SolverError as first:
            failure = first
        zero = np.zeros(nv)
        zero_keeps = hard.unit_violation(zero) == 0.0 and not np.any(hard.d != 0.0)
        # Only what scaling explains is taken over: an ill-conditioned H or rows of very
        # different sizes, or a conflict reported where v = 0 holds. Any other failure
        # (an iteration limit the user set, a real conflict) is the backend's to report.
        explained = _ill_conditioned(H) or _badly_scaled(A, layout.Ai, hard)
        if not (explained or (isinstance(failure, InfeasibleError) and zero_keeps)):
            raise failure
        from ..backends import fallback_backends, get_backend

        # The kernel's QP first: its QR factor keeps what H's squaring loses (on the
        # residual form, the dense QPs were seen to stop 5e-4 above the optimum).
        v = self._on_kernel(layout, hard)
        if v is not None:
            result.fallback = f"kernel (its weighted QP; {failure.status})"
            return v
        qp = self._residual_qp(A, b, hard, layout)
        others = [get_backend(n) for n in fallback_backends(self.backend.name)]
        for backend in [self.backend, *others]:
            try:
                x = backend.solve(qp, slot="weighted-residual", **_trusted(backend))
            except SolverError:
                continue
            result.fallback = f"{backend.name} (the QP in residual form; {failure.status})"
            return np.asarray(x[:nv])
        if not zero_keeps:
            raise failure
        result.fallback = (
            f"no backend solved the QP ({failure.status}); v = 0, which keeps every limit "
            "and hard row, is returned"
        )
        self._unsolved = True
        return zero

    def _on_kernel(self, layout: ProblemLayout, hard: HardSet) -> np.ndarray | None:
        """The compiled kernel's weighted QP on the same rows (None if absent or failed).

        It factors an ill-conditioned H by the QR of ``[A; √λ I]`` (cpp/kernel/weighted.cpp),
        which no backend here is given; an exact stand-in, as the kernel is for the cascade.
        """
        from .. import kernel

        if not kernel.available():
            return None
        v, residuals = np.zeros(layout.nv), np.zeros(layout.levels)
        solver = kernel.module().Weighted(damping=self.damping, tolerance=1e-9, fast_path=False)
        solver.bind(*layout.kernel_buffers(), v, residuals)
        status, _, violation, eq_violation = solver.solve()
        scale = 1.0 + float(np.max(np.abs(v), initial=0.0))
        if status != 0 or max(violation, eq_violation) > 1e-8 * scale:
            return None
        return v

    def _slack_qp(self, H: np.ndarray, g: np.ndarray, hard: HardSet, layout: ProblemLayout) -> QP:
        """The QP over ``x = (v, s)``: one slack per inequality-task row, costed ``cⱼ²``.

        Every hard and inequality row is divided by its norm (its slack then costed
        ``(cⱼ ‖aⱼ‖)²``): the same QP, whatever scale the tasks wrote their rows in.
        """
        nv, mi = H.shape[0], layout.Ai.shape[0]
        n = nv + mi
        Ai, li, ui, norms = unit_rows(layout.Ai, layout.lower, layout.upper)
        if mi:
            Hx = np.zeros((n, n))
            Hx[:nv, :nv] = H
            Hx.flat[nv * (n + 1) :: n + 1] = np.maximum((layout.cost * norms) ** 2, self.damping)
            gx = np.concatenate([g, np.zeros(mi)])
        else:
            Hx, gx = H, g
        qp = QP(Hx, gx)
        if hard.has_box:
            qp.lb = np.concatenate([hard.lb, np.full(mi, -np.inf)]) if mi else hard.lb
            qp.ub = np.concatenate([hard.ub, np.full(mi, np.inf)]) if mi else hard.ub
        if hard.E.shape[0]:
            E, d, _, _ = unit_rows(hard.E, hard.d, hard.d)
            qp.A_eq = np.hstack([E, np.zeros((hard.E.shape[0], mi))])
            qp.b_eq = d
        rows, lo, hi = [], [], []
        if hard.C.shape[0]:
            C, l, u, _ = unit_rows(hard.C, hard.l, hard.u)
            rows.append(np.hstack([C, np.zeros((hard.C.shape[0], mi))]))
            lo.append(l)
            hi.append(u)
        if mi:
            rows.append(np.hstack([Ai, -np.eye(mi)]))
            lo.append(li)
            hi.append(ui)
        if rows:
            qp.C, qp.l, qp.u = np.vstack(rows), np.concatenate(lo), np.concatenate(hi)
        return qp

    def _residual_qp(
        self, A: np.ndarray, b: np.ndarray, hard: HardSet, layout: ProblemLayout
    ) -> QP:
        """The same QP over ``x = (v, r, s)`` with ``r = A v − b``: a diagonal Hessian.

        ``min ½ λ‖v‖² + ½‖r‖² + ½‖diag(c ‖aⱼ‖) s‖²`` subject to ``[A −I] (v, r) = b``
        (each row divided by its norm) and the rows of :meth:`_slack_qp`.
        """
        nv, m, mi = A.shape[1], A.shape[0], layout.Ai.shape[0]
        n = nv + m + mi
        H = np.zeros((n, n))
        H.flat[: nv * (n + 1) : n + 1] = self.damping
        H.flat[nv * (n + 1) : (nv + m) * (n + 1) : n + 1] = 1.0
        Ai, li, ui, norms = unit_rows(layout.Ai, layout.lower, layout.upper)
        if mi:
            H.flat[(nv + m) * (n + 1) :: n + 1] = np.maximum(
                (layout.cost * norms) ** 2, self.damping
            )
        qp = QP(H, np.zeros(n))
        if hard.has_box:
            free = np.full(m + mi, np.inf)
            qp.lb, qp.ub = np.concatenate([hard.lb, -free]), np.concatenate([hard.ub, free])
        eq = [np.hstack([A, -np.eye(m), np.zeros((m, mi))])]
        rhs = [b]
        if hard.E.shape[0]:
            eq.append(np.hstack([hard.E, np.zeros((hard.E.shape[0], m + mi))]))
            rhs.append(hard.d)
        Aeq, beq = np.vstack(eq), np.concatenate(rhs)
        qp.A_eq, qp.b_eq, _, _ = unit_rows(Aeq, beq, beq)
        rows, lo, hi = [], [], []
        if hard.C.shape[0]:
            C, l, u, _ = unit_rows(hard.C, hard.l, hard.u)
            rows.append(np.hstack([C, np.zeros((hard.C.shape[0], m + mi))]))
            lo.append(l)
            hi.append(u)
        if mi:
            rows.append(np.hstack([Ai, np.zeros((mi, m)), -np.eye(mi)]))
            lo.append(li)
            hi.append(ui)
        if rows:
            qp.C, qp.l, qp.u = np.vstack(rows), np.concatenate(lo), np.concatenate(hi)
        return qp

    def _solve_qp(self, qp: QP) -> np.ndarray:
        """The backend's answer ``x``; an infeasible QP is blamed on the hard constraints."""
        try:
            return self.backend.solve(qp, slot="weighted", **_trusted(self.backend))
        except InfeasibleError as exc:
            raise InfeasibleError(
                f"{exc} — the hard constraints "
                f"({', '.join(constraint_labels(self.spec.constraints)) or 'limits'}) "
                "cannot all hold within the limits",
                backend=exc.backend,
                status=exc.status,
                conflicting=exc.conflicting,
            ) from exc

    @staticmethod
    def _closed_form(H: np.ndarray, g: np.ndarray, hard: HardSet) -> np.ndarray | None:
        """Unconstrained (or equality-constrained) minimiser; None if the KKT system is singular."""
        try:
            if hard.E.shape[0] == 0:
                lapack_ = lapack()
                L, info = lapack_.dpotrf(H, lower=1, clean=0)
                if info != 0:
                    return None
                x, info = lapack_.dpotrs(L, -g, lower=1)
                return x if info == 0 else None
            me = hard.E.shape[0]
            K = np.block([[H, hard.E.T], [hard.E, np.zeros((me, me))]])
            sol = np.linalg.solve(K, np.concatenate([-g, hard.d]))
            v = sol[: H.shape[0]]
            if np.linalg.norm(hard.E @ v - hard.d) > 1e-9 * (1 + np.linalg.norm(hard.d)):
                return None
            return v
        except np.linalg.LinAlgError:  # scipy.linalg's is the same class
            return None


def _ill_conditioned(H: np.ndarray) -> bool:
    """True if H's Cholesky factor fails or its diagonal spans more than 1e5 (H past 1e10).

    Past that, DAQP was seen to fail feasible QPs (iteration limit, false infeasibility);
    the kernel switches to its QR factor later, at 1e7 (cpp/kernel/weighted.cpp).
    """
    L, info = lapack().dpotrf(H, lower=1, clean=0)
    if info != 0:
        return True
    diag = np.abs(np.diagonal(L))
    return bool(diag.size and diag.max() > 1e5 * diag.min())


def _badly_scaled(A: np.ndarray, Ai: np.ndarray, hard: HardSet) -> bool:
    """True if the rows' norms (objective, inequality, hard) span more than 1e6."""
    norms = np.concatenate(
        [np.sqrt(np.einsum("ij,ij->i", M, M)) for M in (A, Ai, hard.C, hard.E) if M.shape[0]]
        or [np.ones(1)]
    )
    norms = norms[norms > 0.0]
    return bool(norms.size and norms.max() > 1e6 * norms.min())
