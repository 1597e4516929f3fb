"""A QP backend written outside taskqp: quadprog called directly (the "Add a backend" guide).

Importing this module registers the backend as ``"quadprog_direct"``; then
``tq.Solver(stack, solver="quadprog_direct")`` uses it.
"""

from __future__ import annotations

from collections.abc import Hashable

import numpy as np
import quadprog

from taskqp.backends import QP, Backend, DenseQP, QPSolution, register_backend
from taskqp.backends.errors import failure


class QuadprogDirect(Backend):
    """quadprog's Goldfarb–Idnani solver, without qpsolvers in between (needs H ≻ 0)."""

    name = "quadprog_direct"
    exact = True  # active set: answers exact to rounding
    tolerance = 1e-9  # what the shared checks hold its answers to

    def solve_prepared(
        self, qp: QP, dense: DenseQP, slot: Hashable, level: int | None
    ) -> QPSolution:
        # quadprog wants  min ½xᵀGx − aᵀx  s.t.  Mᵀx ≥ b, the first `meq` rows equalities.
        finite_u, finite_l = np.isfinite(dense.u), np.isfinite(dense.l)
        rows = [dense.A_eq, -dense.C[finite_u], dense.C[finite_l]]
        sides = [dense.b_eq, -dense.u[finite_u], dense.l[finite_l]]
        if dense.has_bounds:
            finite_ub, finite_lb = np.isfinite(dense.ub), np.isfinite(dense.lb)
            eye = np.eye(dense.n)
            rows += [-eye[finite_ub], eye[finite_lb]]
            sides += [-dense.ub[finite_ub], dense.lb[finite_lb]]
        M, b = np.vstack(rows), np.concatenate(sides)
        try:
            x, _, _, (iterations, _), lagrange, _ = quadprog.solve_qp(
                dense.H, -dense.g, M.T if b.size else None, b if b.size else None, dense.n_eq
            )
        except ValueError as exc:  # quadprog's way of saying "infeasible" or "not definite"
            infeasible = "constraints" in str(exc)
            raise failure(self.name, str(exc), level, infeasible=infeasible) from exc
        # quadprog's multipliers λ ≥ 0 satisfy Gx − a − Mλ = 0; taskqp's convention
        # (QPSolution) is Hx + g + A_eqᵀy + Cᵀz + z_box = 0, z > 0 on an upper side.
        k = dense.n_eq
        nu, nl = int(finite_u.sum()), int(finite_l.sum())
        y_eq = -lagrange[:k]
        z_in = np.zeros(dense.n_in)
        z_in[finite_u] += lagrange[k : k + nu]
        z_in[finite_l] -= lagrange[k + nu : k + nu + nl]
        z_box = None
        if dense.has_bounds:
            rest = lagrange[k + nu + nl :]
            nub = int(finite_ub.sum())
            z_box = np.zeros(dense.n)
            z_box[finite_ub] += rest[:nub]
            z_box[finite_lb] -= rest[nub:]
        return QPSolution(x, y_eq, z_in, z_box, "optimal", int(iterations))


register_backend(
    QuadprogDirect.name,
    QuadprogDirect,
    exact=True,
    module="quadprog",
    note="quadprog called directly (an example backend)",
)
