"""A slow, obviously-correct lexicographic reference for the tests.

Full-space cascade: level k minimises its residual over all of v subject to
the box, the hard constraints, and "every higher equality level keeps its
optimal A_j v" (imposed on an orthonormal row basis so the solver sees no
dependent equalities), and "every higher inequality level keeps its optimal
slacks". Each level is one QP solved with quadprog through qpsolvers — a
different solver and a different algorithm (no null-space reduction, no fast
path) from taskqp's cascade.
"""

from __future__ import annotations

import numpy as np
import qpsolvers

REG = 1e-11


def _row_basis(E: np.ndarray, c: np.ndarray, tol: float = 1e-9):
    if E.shape[0] == 0:
        return E, c
    U, S, _ = np.linalg.svd(E, full_matrices=False)
    keep = S > tol * max(1.0, S[0])
    # E v = c  <=>  (Uᵀ E) v = Uᵀ c on the retained rows (c lies in range(E) by construction)
    return (U[:, keep].T @ E), U[:, keep].T @ c


EQ_TOL = 1e-9


def _qp(H, g, lb, ub, A_eq, b_eq, G_lo, g_lo, G_hi, g_hi):
    # "Keep the optimum of the levels above" as |A v - c| <= 1e-9 rather than an exact
    # equality: quadprog declares degenerate equality-plus-active-bound sets inconsistent.
    G = np.vstack([G_hi, -G_lo, A_eq, -A_eq])
    h = np.concatenate([g_hi, -g_lo, b_eq + EQ_TOL, -b_eq + EQ_TOL])
    x = qpsolvers.solve_qp(
        H,
        g,
        G=G if G.shape[0] else None,
        h=h if G.shape[0] else None,
        lb=lb,
        ub=ub,
        solver="quadprog",
    )
    if x is None:
        raise RuntimeError("reference QP failed")
    return x


def lexicographic_reference(levels, nv, lb=None, ub=None):
    """levels: list of ("eq", A, b) or ("ineq", A, l, u). Returns v and per-level values."""
    lb = np.full(nv, -1e10) if lb is None else np.where(np.isfinite(lb), lb, -1e10)
    ub = np.full(nv, 1e10) if ub is None else np.where(np.isfinite(ub), ub, 1e10)
    E = np.zeros((0, nv))
    c = np.zeros(0)
    keep_A, keep_l, keep_u = np.zeros((0, nv)), np.zeros(0), np.zeros(0)
    v = np.zeros(nv)
    values = []
    for item in levels:
        Eb, cb = _row_basis(E, c)
        if item[0] == "eq":
            _, A, b = item
            H = A.T @ A + REG * np.eye(nv)
            g = -A.T @ b
            v = _qp(H, g, lb, ub, Eb, cb, keep_A, keep_l, keep_A, keep_u)
            values.append(float(np.linalg.norm(A @ v - b)))
            E = np.vstack([E, A])
            c = np.concatenate([c, A @ v])
        else:
            _, A, l, u = item
            m = A.shape[0]
            n = nv + m
            H = np.diag(np.concatenate([np.full(nv, REG), np.ones(m)]))
            g = np.zeros(n)
            pad = lambda M, m=m: np.hstack([M, np.zeros((M.shape[0], m))])  # noqa: E731
            A_eq = pad(Eb)
            Gs = np.hstack([A, -np.eye(m)])
            G_lo = np.vstack([pad(keep_A), Gs])
            lo = np.concatenate([keep_l, np.where(np.isfinite(l), l, -1e10)])
            hi = np.concatenate([keep_u, np.where(np.isfinite(u), u, 1e10)])
            x = _qp(
                H,
                g,
                np.concatenate([lb, np.full(m, -1e10)]),
                np.concatenate([ub, np.full(m, 1e10)]),
                A_eq,
                cb,
                G_lo,
                lo,
                G_lo,
                hi,
            )
            v, s = x[:nv], x[nv:]
            values.append(float(np.linalg.norm(s)))
            keep_A = np.vstack([keep_A, A])
            keep_l = np.concatenate([keep_l, np.where(np.isfinite(l), l + s - 1e-9, -1e10)])
            keep_u = np.concatenate([keep_u, np.where(np.isfinite(u), u + s + 1e-9, 1e10)])
    return v, values


def level_equality_rows(level, configuration, dt):
    """``(diag(c) A, c ∘ b)`` of a level's equality tasks, and their rows, written out.

    The tests' own route to a level's rows, independent of the layout the
    formulations read: each task's checked ``compute_rows``, rows of cost zero
    left out (they add nothing to any objective), stacked in the level's order.
    """
    rows = [t.compute_rows(configuration, dt) for t in level.tasks if not t.is_inequality]
    if not rows:
        return np.zeros((0, configuration.nv)), np.zeros(0), rows
    A = np.vstack([(r.A * r.cost[:, None])[r.cost != 0] for r in rows])
    b = np.concatenate([(r.b * r.cost)[r.cost != 0] for r in rows])
    return A, b, rows


def level_inequality_rows(level, configuration, dt):
    """Bounds of a level's inequality tasks, each task's own ``compute_bounds``."""
    return [t.compute_bounds(configuration, dt) for t in level.tasks if t.is_inequality]
