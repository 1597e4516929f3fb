"""Badly scaled stacks, as a user might write them, and a scale-aware independent check.

One case (:func:`scaled_case`) is a plain joint vector of ``nv`` (3 to 8) entries with:

- a velocity box ``|v_j| ≤ v_max_j``, each ``v_max_j`` drawn from 1e-9 to 1e3;
- 2 to 4 priority levels, each a :class:`~taskqp.LinearTask`, a
  :class:`~taskqp.LinearInequalityTask` or both, whose rows are scaled by
  ``10^U(-spread, spread)`` one by one, with zero rows (some with a nonzero
  target: an objective nobody can reach), exact duplicates, rank-1 levels, and
  free, one-sided and two-sided bounds;
- sometimes hard constraints (equalities ``E v = 0``, inequalities whose sides
  keep 0), scaled the same way, zero and duplicated rows included.

``v = 0`` keeps every hard row and the box, so a solver that reports a conflict
is wrong. :func:`check` decides whether an answer is right without the code
under test: the rows come from the generator's own arrays, every constraint row
is divided by its norm (which leaves every feasible set as it is), and each
level is compared with the optimum of one quadprog QP over every velocity that
keeps the hard set, the box and the levels above at the values the answer
gives them (``tests/_kernel_cases.py`` does the same for well-scaled problems;
its absolute tolerances and its 1e10 stand-in for infinity do not fit rows of
1e9). Tolerances are relative: to each row's norm, to the level's largest row
and to the size of the velocities involved.

What the library truncates by design is granted, no more: singular values of a
level at or below ``eps`` (1e-4, absolute) are dropped, which may cost a level
``eps`` times the velocity it would have moved; the cascade's regulariser ``μ``
and the weighted QP's damping ``λ`` cost what their terms weigh.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

import taskqp as tq
from taskqp.exceptions import TaskqpError

DT = 0.01
EPS = 1e-4  # taskqp.linalg.DEFAULT_EPS: the solve uses the default
MU = 1e-10  # the cascade's default regularisation
LAMBDA = 1e-9  # the weighted QP's default damping
#: Relative tolerance of the checks of hard rows and level optima.
RTOL = 1e-7
#: The box, relative to each side: a limit is what a robot must never exceed.
BOX_RTOL = 1e-9


@dataclass
class RawLevel:
    """``min ‖A v − b‖² + ‖c ∘ s‖²`` with ``li ≤ Ai v − s ≤ ui`` (A, b already weighted)."""

    A: np.ndarray
    b: np.ndarray
    Ai: np.ndarray
    li: np.ndarray
    ui: np.ndarray
    ci: np.ndarray


@dataclass
class ScaledCase:
    """One badly scaled problem: the taskqp objects and the same data as plain arrays."""

    seed: int
    spread: float
    nv: int
    stack: tq.Stack
    limits: list
    constraints: list
    levels: list[RawLevel]
    E: np.ndarray
    d: np.ndarray
    C: np.ndarray
    l: np.ndarray
    u: np.ndarray
    v_max: np.ndarray
    notes: list[str] = field(default_factory=list)

    @property
    def lb(self) -> np.ndarray:
        return -self.v_max

    @property
    def ub(self) -> np.ndarray:
        return self.v_max


def _rows(rng: np.random.Generator, m: int, nv: int, spread: float, rank1: bool) -> np.ndarray:
    """``m`` rows scaled one by one, with zero rows and exact duplicates among them."""
    if rank1:
        A = np.outer(rng.standard_normal(m), rng.standard_normal(nv))
    else:
        A = rng.standard_normal((m, nv))
    A *= 10.0 ** rng.uniform(-spread, spread, m)[:, None]
    for i in range(m):
        kind = rng.random()
        if kind < 0.12:
            A[i] = 0.0
        elif kind < 0.24 and i > 0:
            A[i] = A[rng.integers(i)]
    return A


def _inequality_sides(
    rng: np.random.Generator, A: np.ndarray, keep_zero: bool
) -> tuple[np.ndarray, np.ndarray]:
    """Free, one-sided or two-sided bounds in the rows' own units (0 inside if keep_zero)."""
    m = A.shape[0]
    scale = np.linalg.norm(A, axis=1)
    scale = np.where(scale > 0.0, scale, 10.0 ** rng.uniform(-3, 3, m))
    lo, hi = np.full(m, -np.inf), np.full(m, np.inf)
    for i in range(m):
        centre = 0.0 if keep_zero else rng.standard_normal()
        width = rng.uniform(0.0, 1.0) if keep_zero else rng.uniform(0.05, 1.0)
        kind = rng.integers(4)  # 0 free, 1 lower only, 2 upper only, 3 both
        if kind in (1, 3):
            lo[i] = (centre - width) * scale[i]
        if kind in (2, 3):
            hi[i] = (centre + width) * scale[i]
    return lo, hi


def scaled_case(seed: int, spread: float) -> ScaledCase:
    """The problem of ``seed`` with rows scaled by up to ``10^±spread`` (see the module)."""
    rng = np.random.default_rng(seed)
    nv = int(rng.integers(3, 9))
    v_max = 10.0 ** rng.uniform(-9, 3, nv)
    levels, raw = [], []
    for k in range(int(rng.integers(2, 5))):
        kind = ("eq", "ineq", "both")[int(rng.integers(3))]
        tasks: list = []
        m = int(rng.integers(1, nv + 2))
        A = np.zeros((0, nv))
        b = np.zeros(0)
        Ai = np.zeros((0, nv))
        li = ui = ci = np.zeros(0)
        if kind in ("eq", "both"):
            A = _rows(rng, m, nv, spread, rank1=rng.random() < 0.25)
            norms = np.linalg.norm(A, axis=1)
            b = rng.standard_normal(m) * np.where(norms > 0, norms, 10.0 ** rng.uniform(-3, 3, m))
            b[(norms == 0) & (rng.random(m) < 0.5)] = 0.0
            cost = 10.0 ** rng.uniform(-1, 1)
            tasks.append(tq.LinearTask(A, b, cost=cost, name=f"eq{k}"))
            A, b = A * cost, b * cost
        if kind in ("ineq", "both"):
            mi = int(rng.integers(1, nv + 2))
            Ai = _rows(rng, mi, nv, spread, rank1=rng.random() < 0.25)
            li, ui = _inequality_sides(rng, Ai, keep_zero=False)
            ci = np.full(mi, 10.0 ** rng.uniform(-1, 1))
            tasks.append(
                tq.LinearInequalityTask(Ai, lower=li, upper=ui, cost=ci[0], name=f"ineq{k}")
            )
        levels.append(tasks)
        raw.append(RawLevel(A, b, Ai, li, ui, ci))
    constraints: list = []
    E, d = np.zeros((0, nv)), np.zeros(0)
    C, l, u = np.zeros((0, nv)), np.zeros(0), np.zeros(0)
    if rng.random() < 0.5:
        C = _rows(rng, int(rng.integers(1, nv + 1)), nv, spread, rank1=rng.random() < 0.25)
        l, u = _inequality_sides(rng, C, keep_zero=True)
        constraints.append(tq.LinearInequalityTask(C, lower=l, upper=u, name="hard_ineq"))
    if rng.random() < 0.3:
        E = _rows(rng, int(rng.integers(1, max(2, nv // 2))), nv, spread, rank1=False)
        d = np.zeros(E.shape[0])
        constraints.append(tq.LinearTask(E, d, name="hard_eq"))
    return ScaledCase(
        seed,
        spread,
        nv,
        tq.Stack(levels),
        [tq.VelocityLimit(v_max=v_max)],
        constraints,
        raw,
        E,
        d,
        C,
        l,
        u,
        v_max,
    )


def solve_case(case: ScaledCase, method: str, solver: str | None):
    """The library's answer and its ``last_result`` (raises what the library raises)."""
    s = tq.Solver(
        case.stack,
        method=method,
        solver=solver,
        limits=case.limits,
        constraints=case.constraints or None,
    )
    v = s.solve(np.zeros(case.nv), DT)
    return v, s.last_result


# ------------------------------------------------------------------- the check
def _violation(Av: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    return np.maximum(lo - Av, 0.0) + np.maximum(Av - hi, 0.0)


def _signed(Av: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    return np.where(Av > hi, Av - hi, np.where(Av < lo, Av - lo, 0.0))


def hard_failures(case: ScaledCase, v: np.ndarray) -> list[str]:
    """The box and the hard rows at ``v``, each relative to its own size."""
    out = []
    if not np.all(np.isfinite(v)):
        return ["non-finite velocity"]
    over = np.maximum(np.abs(v) - case.v_max, 0.0)
    if np.any(over > BOX_RTOL * case.v_max):
        j = int(np.argmax(over / case.v_max))
        out.append(f"box of v[{j}] ({case.v_max[j]:.3g}) broken by {over[j]:.3g}")
    vn = float(np.linalg.norm(v))
    for name, M, lo, hi in (
        ("inequality", case.C, case.l, case.u),
        ("equality", case.E, case.d, case.d),
    ):
        if not M.shape[0]:
            continue
        norms = np.linalg.norm(M, axis=1)
        bad = _violation(M @ v, lo, hi)
        finite = np.where(np.isfinite(lo), np.abs(lo), 0.0) + np.where(
            np.isfinite(hi), np.abs(hi), 0.0
        )
        allowed = RTOL * (norms * vn + finite) + 1e-300
        worst = bad / allowed
        if np.any(worst > 1.0):
            i = int(np.argmax(worst))
            out.append(f"hard {name} row {i} (norm {norms[i]:.3g}) broken by {bad[i]:.3g}")
    return out


def _null_basis(rows: np.ndarray, nv: int) -> np.ndarray:
    """Orthonormal basis of ``{w : rows w = 0}`` after dividing every row by its norm."""
    norms = np.linalg.norm(rows, axis=1)
    rows = rows[norms > 0] / norms[norms > 0, None]
    if not rows.shape[0]:
        return np.eye(nv)
    _, S, Vt = np.linalg.svd(rows)
    rank = int(np.count_nonzero(S > 1e-9 * S[0]))
    return Vt[rank:].T


def _quadprog(H, q, G, lo, hi) -> np.ndarray | None:
    """``min ½xᵀHx + qᵀx`` s.t. ``lo ≤ G x ≤ hi`` by quadprog (unit rows, x = 0 feasible)."""
    import qpsolvers

    fl, fu = np.isfinite(lo), np.isfinite(hi)
    A = np.vstack([G[fu], -G[fl]])
    for widen in (0.0, 1e-12, 1e-10):
        b = np.concatenate([hi[fu], -lo[fl]]) + widen * (
            1.0 + np.abs(np.concatenate([hi[fu], lo[fl]]))
        )
        try:
            x = qpsolvers.solve_qp(
                H, q, A if A.shape[0] else None, b if A.shape[0] else None, solver="quadprog"
            )
        except ValueError:
            x = None
        if x is not None:
            return x
    return None


@dataclass
class LevelCheck:
    value: float  # the level's value at v (normalised units)
    optimum: float
    allowed: float


def _level_value(level: RawLevel, v: np.ndarray) -> float:
    r = level.A @ v - level.b
    s = level.ci * _violation(level.Ai @ v, level.li, level.ui)
    return float(np.sqrt(r @ r + s @ s))


def level_check(case: ScaledCase, k: int, v: np.ndarray) -> LevelCheck | None:
    """Level ``k``'s value at ``v`` against its optimum with everything above held at ``v``.

    None if quadprog could not solve the reference (counted by the callers).
    """
    nv = case.nv
    level = case.levels[k]
    held_eq = np.vstack([case.E] + [lv.A for lv in case.levels[:k]])
    N = _null_basis(held_eq, nv)
    r = N.shape[1]
    value = _level_value(level, v)
    # The level in units of its largest row (objective rows, and slack rows by their cost).
    ineq_norms = np.linalg.norm(level.Ai, axis=1)
    scale = max(
        float(np.max(np.linalg.norm(level.A, axis=1), initial=0.0)),
        float(np.max(ineq_norms * level.ci, initial=0.0)),
    )
    if scale == 0.0 or r == 0:
        return LevelCheck(value, value, value)
    A, b = level.A / scale, level.b / scale
    keep = (ineq_norms > 0) & (np.isfinite(level.li) | np.isfinite(level.ui))
    fixed = level.ci[~keep] * _violation(level.Ai[~keep] @ v, level.li[~keep], level.ui[~keep])
    fixed2 = float(fixed @ fixed) / scale**2  # zero rows: their slack is what it is
    Ai = level.Ai[keep] / ineq_norms[keep, None]
    li, ui = level.li[keep] / ineq_norms[keep], level.ui[keep] / ineq_norms[keep]
    cn = level.ci[keep] * ineq_norms[keep] / scale
    mi = Ai.shape[0]
    n = r + mi
    AN = A @ N
    delta = 1e-13
    H = np.zeros((n, n))
    H[:r, :r] = AN.T @ AN + delta * np.eye(r)
    H[r:, r:] = np.diag(np.maximum(cn**2, delta))
    q = np.zeros(n)
    q[:r] = AN.T @ (A @ v - b)
    # Held rows (unit norm): the box and every inequality row above and hard, no worse than at v.
    rows, lo, hi = [N], [np.minimum(case.lb, v) - v], [np.maximum(case.ub, v) - v]
    for M, ml, mu_ in [(case.C, case.l, case.u)] + [
        (lv.Ai, lv.li, lv.ui) for lv in case.levels[:k]
    ]:
        norms = np.linalg.norm(M, axis=1)
        sel = norms > 0
        if not sel.any():
            continue
        Mn, mln, mun = M[sel] / norms[sel, None], ml[sel] / norms[sel], mu_[sel] / norms[sel]
        Mv = Mn @ v
        rows.append(Mn @ N)
        lo.append(np.minimum(mln, Mv) - Mv)
        hi.append(np.maximum(mun, Mv) - Mv)
    G = np.vstack(rows)
    G = np.hstack([G, np.zeros((G.shape[0], mi))])
    lo_all, hi_all = np.concatenate(lo), np.concatenate(hi)
    if mi:
        Av = Ai @ v
        G = np.vstack([G, np.hstack([Ai @ N, -np.eye(mi)])])
        lo_all = np.concatenate([lo_all, li - Av])
        hi_all = np.concatenate([hi_all, ui - Av])
    gn = np.linalg.norm(G, axis=1)
    sel = gn > 1e-12
    G, lo_all, hi_all = G[sel] / gn[sel, None], lo_all[sel] / gn[sel], hi_all[sel] / gn[sel]
    x = _quadprog(H, q, G, lo_all, hi_all)
    if x is None:
        return None
    v_ref = v + N @ x[:r]
    best = _level_value(level, v_ref)
    value_n, best_n = value / scale, best / scale
    reach = float(np.linalg.norm(v) + np.linalg.norm(v_ref))
    # What the library drops by design: σ ≤ eps (absolute, in the rows' units) and μ, λ.
    truncation = EPS * reach / scale
    regulariser2 = 2.0 * max(MU, LAMBDA) * max(1.0 / scale**2, 1.0) * reach**2 + delta * float(
        x[:r] @ x[:r]
    )
    size = np.linalg.norm(b) + float(np.max(np.abs(A), initial=0.0)) * reach + value_n
    allowed = np.sqrt(best_n**2 + fixed2 + regulariser2) + truncation + RTOL * size
    return LevelCheck(np.sqrt(value_n**2), best_n, allowed)


def lexicographic_failures(case: ScaledCase, v: np.ndarray) -> tuple[list[str], int]:
    """Hard-set failures, then each level against its optimum; and the references that failed."""
    out: list[str] = []
    unsolved = 0
    for k in range(len(case.levels)):
        c = level_check(case, k, v)
        if c is None:
            unsolved += 1
            continue
        if c.value > c.allowed:
            out.append(
                f"level {k}: value {c.value:.10g} but {c.optimum:.10g} reachable "
                f"(allowed {c.allowed:.10g})"
            )
    return out, unsolved


def weighted_failures(case: ScaledCase, v: np.ndarray) -> tuple[list[str], int]:
    """The weighted objective at ``v`` against its optimum, as one level of :func:`level_check`.

    ``min ‖A v − b‖² + ‖c ∘ s‖² + λ‖v‖²`` over every level's rows is one level whose
    objective rows are every task's rows and ``√λ I`` (with ``b = 0`` there), checked
    like a lexicographic level with nothing above it.
    """
    nv = case.nv
    A = np.vstack([lv.A for lv in case.levels] + [np.sqrt(LAMBDA) * np.eye(nv)])
    b = np.concatenate([lv.b for lv in case.levels] + [np.zeros(nv)])
    whole = RawLevel(
        A,
        b,
        np.vstack([lv.Ai for lv in case.levels]),
        np.concatenate([lv.li for lv in case.levels]),
        np.concatenate([lv.ui for lv in case.levels]),
        np.concatenate([lv.ci for lv in case.levels]),
    )
    one = ScaledCase(
        case.seed,
        case.spread,
        nv,
        case.stack,
        case.limits,
        case.constraints,
        [whole],
        case.E,
        case.d,
        case.C,
        case.l,
        case.u,
        case.v_max,
    )
    c = level_check(one, 0, v)
    if c is None:
        return [], 1
    if c.value > c.allowed:
        return [
            f"weighted objective {c.value:.10g} but {c.optimum:.10g} reachable "
            f"(allowed {c.allowed:.10g})"
        ], 0
    return [], 0


@dataclass
class Outcome:
    """What one solve of one case gave.

    ``"ok"``; ``"broken"`` (a box side or hard row missed); ``"suboptimal"`` (a level,
    or the weighted objective, worse than its reference); ``"reported unsolved"`` (the
    same, with ``last_result`` saying that no backend solved a QP and the answer kept
    every limit and hard row instead); or the exception's class name.
    """

    kind: str
    detail: str = ""
    unsolved_references: int = 0


def run_case(case: ScaledCase, method: str, solver: str | None) -> Outcome:
    try:
        v, result = solve_case(case, method, solver)
    except TaskqpError as exc:
        return Outcome(type(exc).__name__, str(exc)[:200])
    hard = hard_failures(case, v)
    if hard:
        return Outcome("broken", "; ".join(hard)[:300])
    check = lexicographic_failures if method == "lexicographic" else weighted_failures
    failures, unsolved = check(case, v)
    if failures:
        reported = result is not None and any(getattr(r, "unsolved", False) for r in result.levels)
        kind = "reported unsolved" if reported else "suboptimal"
        return Outcome(kind, "; ".join(failures)[:300] + f" ({result.fallback})", unsolved)
    return Outcome("ok", "", unsolved)
