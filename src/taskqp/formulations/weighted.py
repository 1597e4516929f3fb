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
from ..exceptions import InfeasibleError
from ..problem.hard import HardSet, row_violation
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
        A = layout.A * layout.weights[:, None]
        b = layout.b * layout.weights
        offsets = list(pairwise(layout.eq_offsets.tolist()))
        blocks_A = [A[i:j] for i, j in offsets]
        blocks_b = [b[i:j] for i, j in offsets]
        H = A.T @ A
        H.flat[:: nv + 1] += self.damping
        g = -(A.T @ b)
        Ai, li, ui, ci = layout.Ai, layout.lower, layout.upper, layout.cost
        result = SolveResult(np.zeros(0), self.method, self.backend.name)
        v = self._closed_form(H, g, hard) if self._try_closed_form else None
        if v is not None:
            over = max(hard.inequality_violation(v), row_violation(Ai @ v, li, ui))
            if over > 0.0:
                v = None
        if v is None:
            mi = Ai.shape[0]
            n = nv + mi
            if mi:
                Hx = np.zeros((n, n))
                Hx[:nv, :nv] = H
                Hx.flat[nv * (n + 1) :: n + 1] = np.maximum(ci**2, self.damping)
                gx = np.concatenate([g, np.zeros(mi)])
            else:
                Hx, gx = H, g
            qp = QP(Hx, gx)
            if hard.has_box:
                qp.lb = np.concatenate([hard.lb, np.full(mi, -np.inf)]) if mi else hard.lb
                qp.ub = np.concatenate([hard.ub, np.full(mi, np.inf)]) if mi else hard.ub
            if hard.E.shape[0]:
                qp.A_eq = np.hstack([hard.E, np.zeros((hard.E.shape[0], mi))])
                qp.b_eq = hard.d
            rows, lo, hi = [], [], []
            if hard.C.shape[0]:
                rows.append(np.hstack([hard.C, np.zeros((hard.C.shape[0], mi))]))
                lo.append(hard.l)
                hi.append(hard.u)
            if mi:
                rows.append(np.hstack([Ai, -np.eye(mi)]))
                lo.append(li)
                hi.append(ui)
            if rows:
                qp.C, qp.l, qp.u = np.vstack(rows), np.concatenate(lo), np.concatenate(hi)
            try:
                x = self.backend.solve(qp, slot="weighted", **_trusted(self.backend))
            except InfeasibleError as exc:
                raise InfeasibleError(
                    f"{exc} — the hard constraints "
                    f"({', '.join(constraint_labels(self.spec.constraints)) or 'limits'}) "
                    "cannot all hold within the limits",
                    backend=exc.backend,
                    status=exc.status,
                    conflicting=exc.conflicting,
                ) from exc
            v = x[:nv]
            result.qp_calls = 1
        if result.qp_calls:
            # The closed form was accepted only if it kept every bound (and equality) exactly.
            hard.ensure_holds(v, self.backend, equalities=True)
        if self.fast_path:
            # The QP's minimiser is unique, so the closed form is only a shortcut to it:
            # worth trying next step unless this answer presses on a bound or a row.
            self._try_closed_form = result.qp_calls == 0 or not hard.touches(
                v, max(1e-9, self.backend.tolerance)
            )
        result.v = v.copy()
        for level, A_l, b_l in zip(self.spec.stack, blocks_A, blocks_b, strict=True):
            report = LevelReport(level.label, used_qp=result.qp_calls > 0)
            report.defer_residual(A_l, b_l, result.v)
            result.levels.append(report)
        result.hard, result.active_tolerance = hard, max(1e-9, self.backend.tolerance)
        self.last_result = result
        return v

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
