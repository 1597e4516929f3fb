"""Problems and independent checks for tests/test_kernel.py (the compiled kernel).

Nothing here calls the code under test to decide what is right:

- :func:`gather` evaluates every task's public ``compute_rows`` /
  ``compute_bounds`` and the limits' velocity box itself (it does not use
  taskqp's row gathering nor the kernel's problem layout);
- :func:`level_optimum` is the best value of one level over every velocity that
  keeps the hard constraints, the box and every higher level at the values a
  given velocity achieves: one quadprog QP (daqp if quadprog refuses) through
  qpsolvers per level, as in ``tests/_reference.py`` (no truncation at ``eps``,
  no cascade of bases, no fast path), except that the held equalities are
  imposed exactly, on their affine set, instead of relaxed by 1e-9;
- :func:`kkt_violation` measures a QP answer against its own KKT conditions.

The builders make feasible problems only: ``v = 0`` keeps every hard row and
bound at the configurations they produce, so a solver that reports a conflict
is wrong.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

import taskqp as tq
from taskqp.configuration import as_configuration
from taskqp.limits import velocity_box

DT = 0.01
#: Stands in for an infinite side in the reference QPs (quadprog wants finite data).
BIG = 1e10


# ------------------------------------------------------------------ gathering
@dataclass
class Level:
    """One priority level: ``min ‖A v − b‖² + ‖c ∘ s‖²`` with ``li ≤ Ai v − s ≤ ui``."""

    A: np.ndarray
    b: np.ndarray
    Ai: np.ndarray
    li: np.ndarray
    ui: np.ndarray
    ci: np.ndarray


@dataclass
class Gathered:
    """A stack, its hard constraints and its box evaluated at one configuration."""

    levels: list[Level]
    E: np.ndarray
    d: np.ndarray
    C: np.ndarray
    l: np.ndarray
    u: np.ndarray
    lb: np.ndarray
    ub: np.ndarray
    names: list[str] = field(default_factory=list)

    @property
    def nv(self) -> int:
        return self.lb.size


def _stack_rows(blocks: list[np.ndarray], nv: int) -> np.ndarray:
    return np.vstack(blocks) if blocks else np.zeros((0, nv))


def _cat(parts: list[np.ndarray]) -> np.ndarray:
    return np.concatenate(parts) if parts else np.zeros(0)


def gather(stack: tq.Stack, constraints, limits, cfg, dt: float = DT) -> Gathered:
    """Every level's weighted rows, the hard rows and the box at ``cfg``, from the tasks."""
    cfg = as_configuration(cfg)
    nv = cfg.nv
    levels = []
    for level in stack:
        A, b, Ai, li, ui, ci = [], [], [], [], [], []
        for task in level.tasks:
            if task.is_inequality:
                r = task.compute_bounds(cfg, dt)
                Ai.append(np.asarray(r.A, float))
                li.append(np.asarray(r.lower, float))
                ui.append(np.asarray(r.upper, float))
                ci.append(np.broadcast_to(np.asarray(r.cost, float), (r.A.shape[0],)))
            else:
                r = task.compute_rows(cfg, dt)
                c = np.broadcast_to(np.asarray(r.cost, float), (r.A.shape[0],))
                A.append(np.asarray(r.A, float) * c[:, None])
                b.append(np.asarray(r.b, float) * c)
        levels.append(
            Level(_stack_rows(A, nv), _cat(b), _stack_rows(Ai, nv), _cat(li), _cat(ui), _cat(ci))
        )
    E, d, C, l, u = [], [], [], [], []
    for task in constraints:
        if task.is_inequality:
            r = task.compute_bounds(cfg, dt)
            C.append(r.A)
            l.append(r.lower)
            u.append(r.upper)
        else:
            r = task.compute_rows(cfg, dt)
            keep = np.broadcast_to(np.asarray(r.cost, float), (r.A.shape[0],)) > 0
            E.append(r.A[keep])
            d.append(r.b[keep])
    if limits:
        box = velocity_box(list(limits), cfg, dt)
        lb, ub = np.array(box.lower, float), np.array(box.upper, float)
    else:
        lb, ub = np.full(nv, -np.inf), np.full(nv, np.inf)
    return Gathered(
        levels,
        _stack_rows(E, nv),
        _cat(d),
        _stack_rows(C, nv),
        _cat(l),
        _cat(u),
        lb,
        ub,
        [lv.label for lv in stack],
    )


# ----------------------------------------------------------------- the values
def violation(Av: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """How far each row of ``lo ≤ Av ≤ hi`` is outside (0 inside; ±inf sides never broken)."""
    return np.maximum(lo - Av, 0.0) + np.maximum(Av - hi, 0.0)


def level_value(level: Level, v: np.ndarray) -> float:
    """``sqrt(‖A v − b‖² + ‖c ∘ s(v)‖²)``: what the level minimises, at ``v``."""
    r = level.A @ v - level.b
    s = level.ci * violation(level.Ai @ v, level.li, level.ui)
    return float(np.sqrt(r @ r + s @ s))


def _finite(x: np.ndarray, sign: float) -> np.ndarray:
    return np.where(np.isfinite(x), x, sign * BIG)


def _null_basis(E: np.ndarray, nv: int) -> np.ndarray:
    """Orthonormal basis of ``{w : E w = 0}`` (numpy's SVD, rank at 1e-10 relative)."""
    if not E.shape[0]:
        return np.eye(nv)
    _, S, Vt = np.linalg.svd(E)
    rank = int(np.count_nonzero(S > 1e-10 * max(1.0, S[0])))
    return Vt[rank:].T


def _solve_reference_qp(H, q, G, lo, hi) -> np.ndarray:
    """``min ½xᵀHx + qᵀx`` s.t. ``lo ≤ G x ≤ hi`` (``x = 0`` feasible): quadprog, else daqp.

    Both through qpsolvers. Dual active-set methods may call a feasible QP
    infeasible at a degenerate vertex (``x = 0`` on more rows than there are
    variables, which is where a cascade leaves lower levels); every side is
    widened by 1e-12 (relative) first, then, only if both solvers still refuse,
    by 1e-10. A wider set can only lower the optimum, which makes the check
    that uses it stricter, never looser.
    """
    x = _reference_qp_once(H, q, G, lo, hi)
    # At a degenerate vertex the solvers' own answer may break a side by far more than
    # rounding (7.6e-8 seen), and there the optimum can gain 1e5 times that: such an
    # answer is not a reference. The sides are then pulled in by twice the overshoot
    # (x = 0 stays feasible) until the answer keeps them: a smaller set, an optimum
    # that x really reaches.
    for _ in range(4):
        over = _overshoot(G @ x, lo, hi)
        if over <= REFERENCE_EXACT:
            break
        lo = np.minimum(lo + 2 * over, 0.0)
        hi = np.maximum(hi - 2 * over, 0.0)
        x = _reference_qp_once(H, q, G, lo, hi)
    return x


#: A reference answer must keep every side to this (else it is no reference).
REFERENCE_FEASIBILITY = 1e-9
#: A reference answer breaking a side by more than this is solved again with the sides
#: pulled in: where the levels above leave a thin sliver, even 2e-10 past a side was seen
#: to buy a level 8e-5 (the sliver's width over its length is ~1e-5).
REFERENCE_EXACT = 1e-12


def _overshoot(Gx: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
    return max(float(np.max(lo - Gx, initial=0.0)), float(np.max(Gx - hi, initial=0.0)))


def _reference_qp_once(H, q, G, lo, hi) -> np.ndarray:
    import qpsolvers

    fl, fu = lo > -BIG, hi < BIG
    A = np.vstack([G[fu], -G[fl]])
    for widen in (1e-12, 1e-10):
        b = np.concatenate(
            [hi[fu] + widen * (1 + np.abs(hi[fu])), -lo[fl] + widen * (1 + np.abs(lo[fl]))]
        )
        for solver in ("quadprog", "daqp"):
            x = qpsolvers.solve_qp(
                H, q, A if A.shape[0] else None, b if A.shape[0] else None, solver=solver
            )
            if x is not None:
                return x
    raise RuntimeError("reference QP failed on quadprog and daqp")


def level_optimum(g: Gathered, k: int, v_at: np.ndarray) -> tuple[float, np.ndarray, float]:
    """Best value of level ``k`` over all of R^nv, the levels above held at ``v_at``'s values.

    Held means: the hard equalities and every higher level's ``A v`` equal
    their values at ``v_at`` (imposed exactly, by writing ``v = v_at + N w`` with
    ``N`` an orthonormal basis of the null space of those rows: a relaxed
    equality lets the reference trade a 1e-9 loss above for a large gain below
    on a degenerate problem); every higher inequality row (and hard row) is
    broken by no more than at ``v_at``; the box is kept, widened to contain
    ``v_at`` (whether ``v_at`` keeps the box is checked separately). So
    ``v_at`` itself is feasible and the optimum is at most its value: a level
    of ``v_at`` that is worse than this optimum is not level-optimal.

    Returns the optimum, the velocity that reaches it and what keeping a side
    only as loosely as ``v_at`` does was worth (0 when that velocity keeps every
    side as written; :func:`leeway_gain`).
    """
    nv = g.nv
    level = g.levels[k]
    N = _null_basis(np.vstack([g.E] + [lv.A for lv in g.levels[:k]]), nv)
    r = N.shape[1]
    if r == 0:
        return level_value(level, v_at), v_at, 0.0
    mi = level.Ai.shape[0]
    n = r + mi
    # Variables (w, s): v = v_at + N w; the level's inequality rows li ≤ Ai v − s ≤ ui.
    AN = level.A @ N
    res = level.A @ v_at - level.b
    H = np.zeros((n, n))
    AtA = AN.T @ AN
    H[:r, :r] = AtA + 1e-9 * max(1.0, float(np.trace(AtA)) / r) * np.eye(r)
    H[r:, r:] = np.diag(np.maximum(level.ci**2, 1e-9))
    q = np.zeros(n)
    q[:r] = AN.T @ res
    rows, lo, hi = [N], [np.minimum(g.lb, v_at) - v_at], [np.maximum(g.ub, v_at) - v_at]
    exact_lo, exact_hi = [g.lb - v_at], [g.ub - v_at]
    for Ai, li, ui in [(g.C, g.l, g.u)] + [(lv.Ai, lv.li, lv.ui) for lv in g.levels[:k]]:
        if Ai.shape[0]:
            Av = Ai @ v_at
            rows.append(Ai @ N)
            lo.append(np.minimum(li, Av) - Av)
            hi.append(np.maximum(ui, Av) - Av)
            exact_lo.append(li - Av)
            exact_hi.append(ui - Av)
    G = np.hstack([np.vstack(rows), np.zeros((sum(x.shape[0] for x in rows), mi))])
    lo_all, hi_all = _cat(lo), _cat(hi)
    if mi:
        Av = level.Ai @ v_at
        G = np.vstack([G, np.hstack([level.Ai @ N, -np.eye(mi)])])
        lo_all = np.concatenate([lo_all, level.li - Av])
        hi_all = np.concatenate([hi_all, level.ui - Av])
    lo_all, hi_all = _finite(lo_all, -1), _finite(hi_all, 1)
    x = _solve_reference_qp(H, q, G, lo_all, hi_all)
    v = v_at + N @ x[:r]
    if _overshoot(G @ x, lo_all, hi_all) > REFERENCE_FEASIBILITY:
        # quadprog and DAQP both broke a side that holds with equality at v_at (a
        # degenerate vertex, where pulling the side in is not possible): no optimum
        # to compare with at this level.
        return float("nan"), v, 0.0
    held = np.vstack(rows)
    w = _project(x[:r], held, _finite(_cat(exact_lo), -1), _finite(_cat(exact_hi), 1))
    gain = 0.0
    if w is None:
        # No point keeps the sides as written (v_at breaks some by rounding, and the
        # levels above pin it there): keep them as loosely as v_at does, and say how
        # much that leeway can be worth (see leeway_gain).
        w = _project(x[:r], held, _finite(_cat(lo), -1), _finite(_cat(hi), 1))
        m = held.shape[0]
        exact_lo_all = np.concatenate([_cat(exact_lo), lo_all[m:]])
        exact_hi_all = np.concatenate([_cat(exact_hi), hi_all[m:]])
        exact_lo_all, exact_hi_all = _finite(exact_lo_all, -1), _finite(exact_hi_all, 1)
        gain = leeway_gain(H, q, G, lo_all, hi_all, exact_lo_all, exact_hi_all)
    v = v_at + N @ (x[:r] if w is None else w)
    return level_value(level, v), v, gain


def leeway_gain(H, q, G, lo, hi, exact_lo, exact_hi) -> float:
    """An upper bound on what widening ``[exact_lo, exact_hi]`` to ``[lo, hi]`` lowers the optimum.

    The optimal value of a convex QP is a convex function of its sides, so it
    falls by at most ``Σ |λᵢ| δᵢ`` (multipliers at the wider sides, δ the
    widening). In a level's variables the objective is half the level's squared
    value (up to a constant), so the level's value² may lie up to twice this
    above the reference's.
    """
    import qpsolvers

    fl, fu = lo > -BIG, hi < BIG
    A = np.vstack([G[fu], -G[fl]])
    b = np.concatenate([hi[fu], -lo[fl]])
    b_exact = np.concatenate([exact_hi[fu], -exact_lo[fl]])
    sol = qpsolvers.solve_problem(qpsolvers.Problem(H, q, A, b), solver="quadprog")
    if sol.z is None:
        return float("inf")
    return float(np.abs(sol.z) @ np.maximum(b - b_exact, 0.0))


def _project(w: np.ndarray, G: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray | None:
    """The point nearest ``w`` with ``lo ≤ G w ≤ hi`` held exactly (quadprog, H = I), or None.

    The reference QP's answer may break a side by 1e-10 where its Hessian is
    badly conditioned, and ``v_at`` may break one by as much through the
    rounding of the levels below the one checked. Where the levels above leave
    a thin sliver (multipliers of 3e6 were seen on the mixed family), that much
    is worth 1e-4 of a level's value: a level-optimal velocity would look
    sub-optimal. The reference is therefore moved onto the sides as written
    (``v_at``'s own overshoot not granted), so a better value there is proof.
    """
    import qpsolvers

    if _overshoot(G @ w, lo, hi) == 0.0:
        return w
    fl, fu = lo > -BIG, hi < BIG
    A = np.vstack([G[fu], -G[fl]])
    b = np.concatenate([hi[fu], -lo[fl]])
    x = qpsolvers.solve_qp(np.eye(w.size), -w, A, b, solver="quadprog")
    if x is None or _overshoot(G @ x, lo, hi) > 1e-13 * (1.0 + float(np.max(np.abs(b)))):
        return None
    return x


def minimum_norm_optimum(g: Gathered, v_at: np.ndarray) -> float:
    """Smallest ``‖v‖`` with every level held at ``v_at``'s values (the cascade's last step)."""
    nv = g.nv
    last = Level(np.eye(nv), np.zeros(nv), np.zeros((0, nv)), np.zeros(0), np.zeros(0), np.zeros(0))
    extended = Gathered([*g.levels, last], g.E, g.d, g.C, g.l, g.u, g.lb, g.ub)
    return level_optimum(extended, len(g.levels), v_at)[0]


@dataclass
class Optimality:
    """Per level: the value at ``v``, the independent optimum and the velocity reaching it.

    ``leeway``: what the reference gained from keeping a side only as loosely as
    ``v`` does (0 when its point keeps every side as written; :func:`leeway_gain`).
    """

    values: list[float]
    optima: list[float]
    best: list[np.ndarray] = field(default_factory=list)
    leeway: list[float] = field(default_factory=list)

    def worst_gap(self) -> tuple[int, float]:
        gaps = [(a - b) / (1.0 + b) for a, b in zip(self.values, self.optima, strict=True)]
        k = int(np.argmax(gaps))
        return k, gaps[k]


def level_optimality(g: Gathered, v: np.ndarray) -> Optimality:
    opt = Optimality([], [])
    for k, level in enumerate(g.levels):
        best, v_best, leeway = level_optimum(g, k, v)
        opt.values.append(level_value(level, v))
        opt.optima.append(best)
        opt.best.append(v_best)
        opt.leeway.append(leeway)
    return opt


#: Levels whose reference answer broke a side (so they were not compared), by label.
UNRELIABLE_REFERENCES: list[str] = []

#: The cascade's default regulariser μ (``regularization``): its level QPs put
#: ``½ μ max(1, σ_max²) ‖x_n‖²`` on the directions the level leaves free.
MU = 1e-10


def assert_level_optimal(
    g: Gathered,
    v: np.ndarray,
    rtol: float = 1e-7,
    what: str = "",
    mu: float = MU,
    hard_tol: float = 1e-8,
) -> None:
    """``v`` keeps the hard rows and box (``hard_tol``) and is optimal level by level.

    A level passes when ``value² ≤ best² + 2 μ max(1, σ_max²) (‖v‖ + ‖v_best‖)²`` up to
    ``rtol`` of the level's scale (``1 +`` the larger of its optimum and its value at
    ``v = 0``). The middle term is what the cascade's regulariser may cost by design
    where bounds bind: its level QP minimises the level's objective plus
    ``½ μ max(1, σ_max²)‖x_n‖²`` over the level's free directions ``x_n``, which
    the bounds can make trade against the level's own residual (the Python
    cascade does the same); it matters only for residuals near
    ``sqrt(μ) σ_max ‖v‖`` (≈ 1e-5 for ‖v‖ ≈ 1).
    """
    assert_hard_rows_hold(g, v, what, hard_tol)
    opt = level_optimality(g, v)
    zero = np.zeros(g.nv)
    for k, (got, best) in enumerate(zip(opt.values, opt.optima, strict=True)):
        if np.isnan(best):
            UNRELIABLE_REFERENCES.append(what)  # see level_optimum
            continue
        level = g.levels[k]
        scale = 1.0 + max(best, level_value(level, zero))
        sigma2 = max(1.0, float(np.linalg.norm(level.A, 2)) ** 2 if level.A.size else 0.0)
        reach = float(np.linalg.norm(v) + np.linalg.norm(opt.best[k]))
        allowed = np.sqrt(best**2 + 2.0 * mu * sigma2 * reach**2 + 2.0 * opt.leeway[k])
        allowed += rtol * scale
        assert got <= allowed, (
            f"{what} level {k} ({g.names[k] if g.names else ''}): value {got:.12g} but "
            f"{best:.12g} is reachable with the levels above held (allowed {allowed:.12g})"
        )


def assert_hard_rows_hold(g: Gathered, v: np.ndarray, what: str = "", tol: float = 1e-8) -> None:
    scale = 1.0 + float(np.max(np.abs(v), initial=0.0))
    assert np.all(v >= g.lb - tol), f"{what}: below the box by {np.max(g.lb - v):.3g}"
    assert np.all(v <= g.ub + tol), f"{what}: above the box by {np.max(v - g.ub):.3g}"
    if g.E.shape[0]:
        err = float(np.max(np.abs(g.E @ v - g.d)))
        assert err <= tol * scale, f"{what}: hard equality broken by {err:.3g}"
    if g.C.shape[0]:
        err = float(np.max(violation(g.C @ v, g.l, g.u)))
        assert err <= tol * scale, f"{what}: hard inequality broken by {err:.3g}"


def well_separated(g: Gathered, eps: float, gap: float = 10.0) -> bool:
    """No singular value of a level (in the freedom the levels above leave) lies near ``eps``.

    The cascade truncates singular values at ``eps`` and the full-space
    reference does not: the two describe the same problem when every σ is
    either far below ``eps`` (rounding, e.g. a repeated row) or far above it.
    """
    Z = np.eye(g.nv)
    for A in [g.E] + [lv.A for lv in g.levels]:
        if not A.shape[0] or not Z.shape[1]:
            continue
        _, S, Vt = np.linalg.svd(A @ Z)
        if np.any((S > 1e-10 * max(1.0, S[0])) & (S < gap * eps)):
            return False
        p = int(np.count_nonzero(S > eps))
        Z = Z @ Vt[p:].T
    return True


# ------------------------------------------------------------------- QPs
def kkt_violation(qp: dict, x, y, z, z_box) -> dict[str, float]:
    """Stationarity, primal feasibility and complementarity of ``(x, y, z, z_box)``.

    Sign convention of ``taskqp._kernel.solve_qp``: ``H x + g + A_eqᵀ y + Cᵀ z + z_box = 0``,
    ``z > 0`` only on an active upper side, ``z < 0`` only on an active lower side.
    """
    H, g, A, b, C, l, u, lb, ub = (
        qp[k] for k in ("H", "g", "A_eq", "b_eq", "C", "l", "u", "lb", "ub")
    )
    stat = H @ x + g + A.T @ y + C.T @ z
    if lb.size:
        stat = stat + z_box
    else:
        lb, ub, z_box = np.full(x.size, -np.inf), np.full(x.size, np.inf), np.zeros(x.size)
    Cx = C @ x
    feas = max(
        float(np.max(np.abs(A @ x - b), initial=0.0)),
        float(np.max(violation(Cx, l, u), initial=0.0)),
        float(np.max(violation(x, lb, ub), initial=0.0)),
    )

    def comp(mult, value, lo, hi):
        # |multiplier| x distance to the side it acts on (inf for a side that does not exist)
        up, down = mult > 0, mult < 0
        worst = 0.0
        if up.any():
            worst = max(worst, float(np.max(mult[up] * (hi[up] - value[up]))))
        if down.any():
            worst = max(worst, float(np.max(-mult[down] * (value[down] - lo[down]))))
        return worst

    return {
        "stationarity": float(np.max(np.abs(stat), initial=0.0)),
        "feasibility": feas,
        "complementarity": max(comp(z, Cx, l, u), comp(z_box, x, lb, ub)),
    }


def reference_qp(qp: dict, solver: str) -> np.ndarray | None:
    """The same QP through qpsolvers (one-sided rows, finite box)."""
    import qpsolvers

    C, l, u = qp["C"], qp["l"], qp["u"]
    fl, fu = np.isfinite(l), np.isfinite(u)
    G = np.vstack([C[fu], -C[fl]])
    h = np.concatenate([u[fu], -l[fl]])
    has_eq = qp["A_eq"].shape[0] > 0
    box = qp["lb"].size > 0
    return qpsolvers.solve_qp(
        qp["H"],
        qp["g"],
        G if G.shape[0] else None,
        h if G.shape[0] else None,
        qp["A_eq"] if has_eq else None,
        qp["b_eq"] if has_eq else None,
        lb=_finite(qp["lb"], -1) if box else None,
        ub=_finite(qp["ub"], 1) if box else None,
        solver=solver,
    )


def random_qp(seed: int, n: int, me: int, mc: int, diagonal: bool, p_inf: float, box: bool) -> dict:
    """A feasible strictly convex QP around a random point ``x0`` that keeps every side.

    ``me`` equalities (independent, ``me ≤ n``), ``mc`` two-sided rows whose sides are
    infinite with probability ``p_inf``, and a box with some infinite sides. The
    unconstrained minimiser lies far from ``x0``, so many sides bind.
    """
    rng = np.random.default_rng(seed)
    if diagonal:
        H = np.diag(rng.uniform(0.05, 20.0, n))
    else:
        M = rng.standard_normal((n, n))
        H = M @ M.T + 0.05 * np.eye(n)
    x0 = rng.standard_normal(n)
    g = -H @ (x0 + 3.0 * rng.standard_normal(n))
    A = rng.standard_normal((me, n))
    C = rng.standard_normal((mc, n))
    Cx = C @ x0
    l = Cx - rng.uniform(0.0, 1.0, mc)
    u = Cx + rng.uniform(0.0, 1.0, mc)
    l[rng.random(mc) < p_inf] = -np.inf
    u[rng.random(mc) < p_inf] = np.inf
    if box:
        lb = x0 - rng.uniform(0.0, 1.0, n)
        ub = x0 + rng.uniform(0.0, 1.0, n)
        lb[rng.random(n) < p_inf] = -np.inf
        ub[rng.random(n) < p_inf] = np.inf
    else:
        lb = ub = np.zeros(0)
    return {"H": H, "g": g, "A_eq": A, "b_eq": A @ x0, "C": C, "l": l, "u": u, "lb": lb, "ub": ub}


def solve_kernel_qp(qp: dict, diagonal: bool = False):
    from taskqp import _kernel

    return _kernel.solve_qp(
        qp["H"],
        qp["g"],
        qp["A_eq"],
        qp["b_eq"],
        qp["C"],
        qp["l"],
        qp["u"],
        qp["lb"],
        qp["ub"],
        h_diagonal=diagonal,
    )


# ------------------------------------------------------------ joint-space stacks
@dataclass
class JointProblem:
    """A joint-space stack with its limits, constraints and start ``q`` (a plain vector)."""

    params: tuple
    stack: tq.Stack
    limits: list
    constraints: list
    q: np.ndarray


def joint_problem(
    seed: int,
    nv: int,
    kinds: tuple[str, ...],
    hard: str = "none",
    v_max: float = 0.3,
    rank_drop: bool = True,
) -> JointProblem:
    """Random levels on a plain joint vector (see the kinds below), a binding box.

    kinds, one per level: ``"eq"`` (one LinearTask), ``"eq2"`` (two LinearTasks with
    different per-row costs), ``"ineq"`` (a LinearInequalityTask with one-sided and
    two-sided rows), ``"mixed"`` (a LinearTask and a LinearInequalityTask in one
    level), ``"posture"`` (a PostureTask towards a random target: rows change with q).
    ``hard``: ``"none"``, ``"eq"`` (a LinearTask row with b = 0), ``"ineq"`` (a
    LinearInequalityTask around 0), ``"both"``, or ``"ineq_away"`` (inequality rows that
    v = 0 breaks, around a velocity v₀ inside the box: the hard level must move). The
    box: velocity limits of about ``v_max`` and position limits of a range q lies
    inside, so v = 0 keeps everything but ``"ineq_away"``'s rows.
    """
    rng = np.random.default_rng(seed)

    def linear(name: str) -> tq.LinearTask:
        m = int(rng.integers(1, 5))
        A = rng.standard_normal((m, nv))
        if rank_drop and m > 1 and rng.random() < 0.5:
            A[-1] = rng.uniform(-2, 2) * A[0]  # a rank-deficient level
        cost = rng.uniform(0.3, 3.0, m)
        return tq.LinearTask(A, 3.0 * rng.standard_normal(m), cost=cost, name=name)

    def inequality(name: str) -> tq.LinearInequalityTask:
        m = int(rng.integers(1, 4))
        A = rng.standard_normal((m, nv))
        lo = rng.uniform(-1.0, 0.6, m)
        hi = lo + rng.uniform(0.05, 0.6, m)
        side = rng.integers(0, 3, m)  # 0: lower only, 1: upper only, 2: both
        lo[side == 1] = -np.inf
        hi[side == 0] = np.inf
        return tq.LinearInequalityTask(A, lo, hi, cost=rng.uniform(0.5, 2.0, m), name=name)

    levels = []
    for k, kind in enumerate(kinds):
        if kind == "eq":
            levels.append([linear(f"L{k}")])
        elif kind == "eq2":
            levels.append([linear(f"L{k}a"), linear(f"L{k}b")])
        elif kind == "ineq":
            levels.append([inequality(f"I{k}")])
        elif kind == "mixed":
            levels.append([linear(f"L{k}"), inequality(f"I{k}")])
        elif kind == "posture":
            target = rng.uniform(-1.0, 1.0, nv)
            levels.append([tq.PostureTask(target=target, cost=rng.uniform(0.1, 1.0), gain=0.5)])
        else:
            raise ValueError(kind)
    q_min = -rng.uniform(0.5, 1.5, nv)
    q_max = rng.uniform(0.5, 1.5, nv)
    q = rng.uniform(0.8 * q_min, 0.8 * q_max)
    limits = [
        tq.ConfigurationLimit(gain=0.5, q_min=q_min, q_max=q_max),
        tq.VelocityLimit(v_max=v_max * rng.uniform(0.3, 2.0, nv)),
    ]
    constraints = []
    if hard in ("eq", "both"):
        constraints.append(tq.LinearTask(rng.standard_normal((1, nv)), [0.0], name="hard_eq"))
    if hard in ("ineq", "both"):
        m = 2
        constraints.append(
            tq.LinearInequalityTask(
                rng.standard_normal((m, nv)),
                [-rng.uniform(0.01, 0.2), -np.inf],
                [rng.uniform(0.01, 0.2), rng.uniform(0.0, 0.1)],
                name="hard_ineq",
            )
        )
    if hard == "ineq_away":
        # v₀ well inside the box (and the position limits' velocity bounds, ≥ 5 rad/s at
        # DT = 0.01 s); row 0 asks C₀v ≥ C₀v₀/2 > 0, row 1 a band around C₁v₀.
        v0 = rng.uniform(-0.5, 0.5, nv) * np.minimum(limits[1].v_max, 1.0)
        C = rng.standard_normal((2, nv))
        C[0] *= np.sign(C[0] @ v0) or 1.0
        c0 = C @ v0
        width = rng.uniform(0.01, 0.1)
        constraints.append(
            tq.LinearInequalityTask(
                C, [0.5 * c0[0], c0[1] - width], [np.inf, c0[1] + width], name="hard_away"
            )
        )
    return JointProblem(
        (seed, nv, kinds, hard, v_max, rank_drop), tq.Stack(levels), limits, constraints, q
    )


# ------------------------------------------------------------------- robots
def planar_problem(seed: int, n: int, reach: float):
    """A random planar chain, its tip pulled ``reach`` m away, posture below it.

    Returns ``(robot, cfg, stack, limits, tip)``; a large reach makes the joint
    position and velocity limits bind.
    """
    rng = np.random.default_rng(seed)
    robot = tq.Robot.planar(
        n_links=n,
        link_length=rng.uniform(0.2, 0.5, n),
        q_min=rng.uniform(-2.0, -0.5, n),
        q_max=rng.uniform(0.5, 2.0, n),
        v_max=rng.uniform(0.5, 2.0, n),
    )
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    cfg = tq.Configuration(robot, rng.uniform(0.7 * lo, 0.7 * hi))
    tip = tq.FrameTask(
        "end_effector", position_cost=1.0, orientation_cost=float(rng.choice([0.0, 0.2])), gain=0.5
    )
    T = cfg.get_transform_frame_to_world("end_effector")
    offset = np.zeros(3)
    offset[:2] = reach * rng.standard_normal(2) / np.sqrt(2)
    tip.set_target(pin.SE3(T.rotation, T.translation + offset))
    mid = tq.FrameTask(f"link{n // 2}", position_cost=0.5, orientation_cost=0.0, gain=0.3)
    T = cfg.get_transform_frame_to_world(f"link{n // 2}")
    shift = np.zeros(3)
    shift[:2] = 0.5 * reach * rng.standard_normal(2)
    mid.set_target(pin.SE3(T.rotation, T.translation + shift))
    target = np.clip(cfg.q + reach * rng.uniform(-1.0, 1.0, n), lo, hi)
    posture = tq.PostureTask(target=target, cost=0.1, gain=0.2)
    stack = tq.Stack([[tip], [mid], [posture]])
    limits = [tq.ConfigurationLimit(gain=0.5), tq.VelocityLimit()]
    return robot, cfg, stack, limits, tip


def panda_problem(robot: tq.Robot):
    """Panda: hand pose (level 0), posture (level 1), position and velocity limits."""
    cfg = tq.Configuration(robot)
    hand = tq.FrameTask("panda_hand", position_cost=1.0, orientation_cost=1.0, name="hand")
    hand.set_target_from_configuration(cfg)
    posture = tq.PostureTask(cost=1e-2, name="posture")
    posture.set_target_from_configuration(cfg)
    limits = [tq.ConfigurationLimit(gain=0.5), tq.VelocityLimit()]
    return cfg, hand, tq.Stack([[hand], [posture]]), limits


TALOS_SOLES = ("left_sole_link", "right_sole_link")
TALOS_HANDS = ("gripper_left_base_link", "gripper_right_base_link")


def talos_tasks(cfg: tq.Configuration) -> dict[str, tq.Task]:
    """The benchmark's Talos tasks (benchmarks/problems.py, ``talos()``), targets at ``cfg``."""
    tasks: dict[str, tq.Task] = {}
    for frame in TALOS_SOLES:
        tasks[frame] = tq.FrameTask(frame, position_cost=10.0, orientation_cost=10.0, name=frame)
    tasks["com"] = tq.ComTask(cost=10.0, name="com")
    for frame in TALOS_HANDS:
        tasks[frame] = tq.FrameTask(frame, position_cost=1.0, orientation_cost=1.0, name=frame)
    tasks["base"] = tq.FrameTask("base_link", position_cost=0.0, orientation_cost=1.0, name="base")
    tasks["torso"] = tq.FrameTask(
        "torso_2_link", position_cost=0.0, orientation_cost=1.0, name="torso"
    )
    tasks["posture"] = tq.PostureTask(cost=1e-2, name="posture")
    for name, task in tasks.items():
        if name == "com":
            task.set_target(cfg.get_com_in_world())
        else:
            task.set_target_from_configuration(cfg)
    return tasks


def talos_inside(robot: tq.Robot) -> tq.Configuration:
    """Talos at its reference posture with every joint moved 2 % of its range off its limits.

    (The reference posture has the grippers on a limit, where the box allows no
    positive velocity and no closed-form answer is ever strictly inside it.)
    """
    q = robot.q0.copy()
    lo, hi = robot.model.lowerPositionLimit[7:], robot.model.upperPositionLimit[7:]
    margin = 0.02 * (hi - lo)
    q[7:] = np.clip(q[7:], lo + margin, hi - margin)
    return tq.Configuration(robot, q)


def talos_stack(tasks: dict[str, tq.Task], soles_as_level: bool = True) -> tq.Stack:
    upper = [tasks[f] for f in TALOS_HANDS] + [tasks["base"], tasks["torso"]]
    levels = [[tasks["com"]], upper, [tasks["posture"]]]
    if soles_as_level:
        levels.insert(0, [tasks[f] for f in TALOS_SOLES])
    return tq.Stack(levels)


def moved(pose: pin.SE3, offset) -> pin.SE3:
    return pin.SE3(pose.rotation, pose.translation + np.asarray(offset, float))
