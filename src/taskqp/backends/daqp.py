"""Native DAQP backend (dense dual active set, exact to rounding).

One ``daqp.Model`` per slot: set up once, then updated in place (H, f, A and
the bounds) while the dimensions of that slot stay the same; the previous
active set is kept as a warm start. If a warm-started solve fails, the slot is
rebuilt and solved cold once before any error is raised.

Mapping to DAQP: simple bounds first (DAQP reads the first ``m - mA`` entries
of ``bupper``/``blower`` as bounds on ``x``), then the equality rows (sense 5),
then the inequality rows; DAQP's infinity is 1e30. Singular (PSD) Hessians are
handled by DAQP's automatic proximal regularisation.

Pitfalls of daqp 0.11 dealt with here or in :func:`solve_hierarchy_daqp`:
``f = zeros`` in the hierarchical call returns exitflag -8 (we pass ``f=None``);
DAQP normalises every constraint row, so scaling a row does not weight it.
"""

from __future__ import annotations

from collections.abc import Hashable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..exceptions import InfeasibleError, ShapeError, SolverError, UnknownSolverError
from ._problem import DenseQP, failure, prepare, verify
from ._settings import DAQP_RENAMED, check_settings, daqp_settings
from .backend import QP, Backend

try:
    import daqp as _daqp
except ImportError:  # pragma: no cover - daqp is a dependency, kept optional for slim installs
    _daqp = None

_INF = 1e30
_EQUALITY = 5

#: DAQP exit flags (constants.h of DAQP) as text for messages.
EXITFLAGS = {
    2: "soft optimal",
    1: "optimal",
    -1: "infeasible",
    -2: "cycling",
    -3: "unbounded",
    -4: "iteration limit",
    -5: "nonconvex problem",
    -6: "overdetermined initial active set",
    -7: "time limit",
    -8: "unsupported input",
}


def _status(flag: int) -> str:
    return f"{EXITFLAGS.get(int(flag), 'unknown')} (exitflag {int(flag)})"


def _require() -> Any:
    if _daqp is None:
        raise UnknownSolverError("backend 'daqp' needs the daqp package: `pip install daqp`")
    return _daqp


def _clip_inf(a: np.ndarray) -> np.ndarray:
    return np.clip(a, -_INF, _INF)


@dataclass
class _Arrays:
    A: np.ndarray
    bupper: np.ndarray
    blower: np.ndarray
    sense: np.ndarray


def _to_daqp(qp: DenseQP) -> _Arrays:
    A = (
        np.ascontiguousarray(np.vstack([qp.A_eq, qp.C]))
        if qp.n_eq + qp.n_in
        else np.zeros((0, qp.n))
    )
    box_u = qp.ub if qp.has_bounds else np.zeros(0)
    box_l = qp.lb if qp.has_bounds else np.zeros(0)
    bupper = _clip_inf(np.concatenate([box_u, qp.b_eq, qp.u]))
    blower = _clip_inf(np.concatenate([box_l, qp.b_eq, qp.l]))
    sense = np.zeros(bupper.size, dtype=np.intc)
    sense[box_u.size : box_u.size + qp.n_eq] = _EQUALITY
    return _Arrays(A, bupper, blower, sense)


def _refresh_daqp(qp: DenseQP, arrays: _Arrays) -> None:
    """Write ``qp`` into the arrays :func:`_to_daqp` built for a QP of the same dimensions.

    The slot's DAQP model reads these very buffers, and ``sense`` (which
    holds DAQP's warm-start active set) is left alone.
    """
    nb = qp.n if qp.has_bounds else 0
    ne = qp.n_eq
    bu, bl = arrays.bupper, arrays.blower
    if ne:
        np.copyto(arrays.A[:ne], qp.A_eq)
        bu[nb : nb + ne] = qp.b_eq
        bl[nb : nb + ne] = qp.b_eq
    if qp.n_in:
        np.copyto(arrays.A[ne:], qp.C)
        bu[nb + ne :] = qp.u
        bl[nb + ne :] = qp.l
    if nb:
        bu[:nb] = qp.ub
        bl[:nb] = qp.lb
    # What _clip_inf does, without np.clip's Python-level overhead.
    for side in (bu, bl):
        np.minimum(side, _INF, out=side)
        np.maximum(side, -_INF, out=side)


_largest = np.maximum.reduce  # np.max's Python wrapper costs more than the reduction here


def _quick_feasible(arrays: _Arrays, x: np.ndarray, tolerance: float) -> bool:
    """Sufficient test of :func:`verify`'s condition on DAQP's stacked arrays (fewer numpy calls).

    Unscaled row violations bound the row-norm-scaled ones from above, so a
    pass here implies a pass there; a failure falls back to the exact check.
    """
    bu, bl = arrays.bupper, arrays.blower
    if not bu.size:
        return bool(np.isfinite(x).all())
    nb = bu.size - arrays.A.shape[0]  # simple bounds come first
    values = np.empty(bu.size)
    if nb:
        values[:nb] = x
    np.matmul(arrays.A, x, out=values[nb:])
    viol = bl - values
    np.maximum(viol, values - bu, out=viol)
    worst = float(_largest(viol))  # NaN in x propagates here and fails both tests below
    if worst <= tolerance:  # the scale below is >= 1
        return True
    # Sides clipped to ±_INF are absent sides: they do not set the scale.
    sides = np.abs(np.concatenate([bu, bl]))
    big = float(_largest(np.where(sides < _INF, sides, 0.0)))
    return worst <= tolerance * (1.0 + big)


def independent_equalities(qp: DenseQP, rcond: float = 1e-10) -> DenseQP | None:
    """``qp`` with ``A_eq x = b_eq`` replaced by an orthonormal basis of its rows.

    DAQP stops with exitflag -6 when equality rows are linearly dependent. If
    they are consistent (``b_eq`` in the range of ``A_eq`` up to rounding) the
    basis ``(U_rᵀA_eq) x = U_rᵀ b_eq`` describes the same set; returns None when
    they are inconsistent (the QP is infeasible).
    """
    if qp.n_eq == 0:
        return qp
    U, S, _ = np.linalg.svd(qp.A_eq, full_matrices=False)
    keep = S > rcond * max(1.0, float(S[0]))
    basis = U[:, keep]
    rows, rhs = basis.T @ qp.A_eq, basis.T @ qp.b_eq
    gap = float(np.max(np.abs(basis @ rhs - qp.b_eq)))
    if gap > 1e-9 * (1.0 + float(np.max(np.abs(qp.b_eq)))):
        return None
    return DenseQP(qp.H, qp.g, rows, rhs, qp.C, qp.l, qp.u, qp.lb, qp.ub, qp.has_bounds)


class DaqpBackend(Backend):
    """DAQP, native, dense, exact.

    Args:
        primal_tol: DAQP's primal feasibility tolerance (its default, 1e-6, lets
            inactive constraints be violated by that much; we run tighter).
        iter_limit: Iteration limit per solve.
        **settings: Other DAQP settings (``dual_tol``, ``eps_prox``, ...).

    Raises:
        BackendSettingError: a setting DAQP does not have (``max_iter`` is
            ``iter_limit`` here), or a value of the wrong kind.
    """

    name = "daqp"
    exact = True

    def __init__(self, primal_tol: float = 1e-9, iter_limit: int = 10_000, **settings: Any):
        _require()
        self.settings: dict[str, Any] = {
            "primal_tol": primal_tol,
            "iter_limit": iter_limit,
            **settings,
        }
        check_settings(self.name, self.settings, daqp_settings(), DAQP_RENAMED)
        # Feasibility after the solve is checked at this level, relative to 1 + |rhs|.
        self.tolerance = max(1e-9, 10 * primal_tol)
        # slot -> (dimensions, daqp.Model, the arrays the model reads)
        self._models: dict[Hashable, tuple[tuple, Any, _Arrays]] = {}

    def reset(self) -> None:
        self._models.clear()

    def _setup(self, slot: Hashable, key: tuple, qp: DenseQP, arrays: _Arrays) -> Any:
        model = _require().Model()
        flag, _ = model.setup(
            np.ascontiguousarray(qp.H), qp.g, arrays.A, arrays.bupper, arrays.blower, arrays.sense
        )
        if flag < 0:
            self._models.pop(slot, None)
            return flag
        model.settings = dict(self.settings)
        self._models[slot] = (key, model, arrays)
        return model

    def solve_prepared(
        self, qp: QP, dense: DenseQP, slot: Hashable, level: int | None
    ) -> np.ndarray:
        key = dense.dimensions()
        cached = self._models.get(slot)
        flag = None
        if cached is not None and cached[0] == key:
            model, arrays = cached[1], cached[2]
            _refresh_daqp(dense, arrays)
            model.update(
                H=np.ascontiguousarray(dense.H),
                f=dense.g,
                A=arrays.A if arrays.A.shape[0] else None,
                bupper=arrays.bupper if arrays.bupper.size else None,
                blower=arrays.blower if arrays.blower.size else None,
            )
            x, _, flag, _ = model.solve()
            if flag < 1:  # the warm start may have led DAQP astray: retry cold once
                flag = None
                arrays = _to_daqp(dense)  # a fresh `sense`: DAQP keeps its active set there
        else:
            arrays = _to_daqp(dense)
        if flag is None:
            model = self._setup(slot, key, dense, arrays)
            if isinstance(model, (int, np.integer)):  # setup rejected (e.g. -6)
                return self._fallback(qp, dense, arrays, int(model), level)
            x, _, flag, _ = model.solve()
        if flag < 1:
            self._models.pop(slot, None)
            return self._fallback(qp, dense, arrays, int(flag), level)
        x = np.array(x, dtype=float)
        if _quick_feasible(arrays, x, self.tolerance):
            return x
        return verify(dense, x, self.tolerance, self.name, level)

    def _fallback(
        self, qp: QP, dense: DenseQP, arrays: _Arrays, flag: int, level: int | None
    ) -> np.ndarray:
        """Second opinion after a failed solve.

        With a singular (PSD) Hessian DAQP's proximal iterations can report
        "infeasible" for feasible QPs (seen here with daqp 0.11 on lexicographic
        levels). Infeasibility is therefore confirmed on ``min ½‖x‖²`` under the
        same constraints, which DAQP solves reliably; if the constraints are
        feasible, the QP is retried with stronger proximal regularisation.
        """
        feasible = is_feasible(qp)
        if feasible is False:
            raise failure(self.name, _status(flag), level, infeasible=True)
        reduced = independent_equalities(dense)
        if reduced is not None and reduced.n_eq < dense.n_eq:
            # Dependent (but consistent) equality rows: solve on a basis of them.
            dense, arrays = reduced, _to_daqp(reduced)
            x, _, flag2, _ = _require().solve(
                np.ascontiguousarray(dense.H),
                dense.g,
                arrays.A,
                arrays.bupper,
                arrays.blower,
                arrays.sense,
                **self.settings,
            )
            if flag2 >= 1:
                try:
                    return verify(dense, np.array(x, dtype=float), self.tolerance, self.name, level)
                except SolverError:
                    pass
        H = np.ascontiguousarray(dense.H)
        for retry in _RETRY_SETTINGS:
            settings = {**self.settings, **retry}
            x, _, retry_flag, _ = _require().solve(
                H, dense.g, arrays.A, arrays.bupper, arrays.blower, arrays.sense, **settings
            )
            if retry_flag >= 1:
                try:
                    return verify(dense, np.array(x, dtype=float), self.tolerance, self.name, level)
                except SolverError:
                    continue
        x = self._proximal(dense, arrays)
        if x is not None:
            try:
                return verify(dense, x, self.tolerance, self.name, level)
            except SolverError:
                pass
        raise failure(
            self.name,
            _status(flag),
            level,
            hint="the constraints are feasible but DAQP failed on this QP, also with stronger "
            "proximal regularisation; a singular or very ill-conditioned Hessian is the usual "
            "cause: add damping or use another backend (proxqp, osqp)",
        )

    def _proximal(self, dense: DenseQP, arrays: _Arrays) -> np.ndarray | None:
        """Proximal-point iterations ``min f(x) + ε/2 ‖x − x_k‖²``, converging to a minimiser of f.

        Each subproblem has the Hessian ``H + εI``, which DAQP handles where an
        ill-conditioned H (diagonal entries from 1e-10 to 1, say) with a
        degenerate vertex made it report "infeasible". ε is tried at 1e-6, 1e-4
        and 1e-2 times ``max(1, max Hᵢᵢ)``; the iterations stop when an iterate
        moves less than 1e-13 (relative), which at a vertex takes two steps.
        """
        n = dense.n
        scale = max(1.0, float(np.max(np.diag(dense.H))))
        for factor in (1e-6, 1e-4, 1e-2):
            eps = factor * scale
            model = _require().Model()
            H = np.ascontiguousarray(dense.H + eps * np.eye(n))
            flag, _ = model.setup(
                H, dense.g.copy(), arrays.A, arrays.bupper, arrays.blower, arrays.sense
            )
            if flag < 0:
                continue
            model.settings = dict(self.settings)
            x = np.zeros(n)
            for _ in range(_PROXIMAL_ITERATIONS):
                model.update(f=dense.g - eps * x)
                x_new, _, flag, _ = model.solve()
                if flag < 1:
                    break
                x_new = np.array(x_new, dtype=float)
                step = float(np.max(np.abs(x_new - x)))
                x = x_new
                if step <= 1e-13 * (1.0 + float(np.max(np.abs(x)))):
                    return x
        return None


_PROXIMAL_ITERATIONS = 200

# Settings tried, in order, when a solve fails on a feasible QP.
_RETRY_SETTINGS = (
    {"eps_prox": -1e-4},
    {"eps_prox": -1e-3},
    {"eps_prox": -1e-4, "primal_tol": 1e-10},
)


def is_feasible(qp: QP) -> bool | None:
    """Whether the constraints of ``qp`` admit a point (None if DAQP cannot tell).

    Used by backends whose own status does not separate "infeasible" from other
    failures: it solves ``min ½‖x‖²`` under the same constraints.
    """
    if _daqp is None:
        return None
    dense = prepare(qp, "daqp")
    if dense.n == 0:
        return bool(
            np.all(np.abs(dense.b_eq) == 0) and np.all(dense.l <= 0) and np.all(dense.u >= 0)
        )
    reduced = independent_equalities(dense)
    if reduced is None:
        return False  # inconsistent equalities
    dense = reduced
    arrays = _to_daqp(dense)
    _, _, flag, _ = _daqp.solve(
        np.eye(dense.n),
        np.zeros(dense.n),
        arrays.A,
        arrays.bupper,
        arrays.blower,
        arrays.sense,
        primal_tol=1e-9,
    )
    if flag == -1:
        return False
    if flag >= 1:
        return True
    return None


# --------------------------------------------------------------------------- hierarchy
@dataclass
class HierarchyLevel:
    """One priority level of soft constraints ``lower ≤ A x ≤ upper``.

    An equality row has ``lower == upper``; a one-sided row has ±inf on the free
    side. ``name`` is used in messages.
    """

    A: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    name: str = ""

    @classmethod
    def equality(cls, A: Any, b: Any, name: str = "") -> HierarchyLevel:
        """Rows ``A x ≈ b``."""
        b = np.asarray(b, dtype=float).reshape(-1)
        return cls(np.atleast_2d(np.asarray(A, dtype=float)), b.copy(), b.copy(), name)


def equalize_rows(A: Any, b: Any, weights: Any = None, rcond: float = 1e-12) -> HierarchyLevel:
    """An equality level whose slack norm equals the weighted least-squares residual.

    DAQP normalises each row before penalising its slack, so within one level it
    minimises ``Σ ((aᵢx − bᵢ)/‖aᵢ‖)²`` rather than ``Σ wᵢ (aᵢx − bᵢ)²``. This
    returns rows ``R x ≈ c`` with ``‖R x − c‖² = ‖W^{½}(A x − b)‖² − const`` for
    every x *and* all rows of the same norm, so DAQP's normalisation rescales
    every row by the same factor and minimises the intended objective.

    How: the thin SVD of ``W^{½}A`` gives rows ``σᵢ vᵢᵀ`` (orthogonal, norms σᵢ)
    and right-hand sides ``uᵢᵀW^{½}b``; directions with σᵢ ≤ rcond·σ₁ are dropped
    (they carry no x-dependence). Plane rotations of these rows then make all
    norms equal to their root mean square while keeping ``RᵀR`` and ``Rᵀc``.
    """
    A = np.atleast_2d(np.asarray(A, dtype=float))
    b = np.asarray(b, dtype=float).reshape(-1)
    if b.size != A.shape[0]:
        raise ShapeError(f"equalize_rows: A has {A.shape[0]} rows but b has {b.size} entries")
    if weights is not None:
        w = np.sqrt(np.broadcast_to(np.asarray(weights, dtype=float), b.shape))
        A, b = A * w[:, None], b * w
    if A.size == 0:
        return HierarchyLevel(np.zeros((0, A.shape[1])), np.zeros(0), np.zeros(0))
    U, s, Vt = np.linalg.svd(A, full_matrices=False)
    keep = s > rcond * (s[0] if s.size else 0.0)
    R = s[keep, None] * Vt[keep]
    c = U[:, keep].T @ b
    k = R.shape[0]
    if k > 1:
        # Rotate pairs (one row above, one below the mean squared norm) until equal.
        target = float(np.sum(s[keep] ** 2) / k)
        for _ in range(k - 1):
            sq = np.einsum("ij,ij->i", R, R)
            i, j = int(np.argmax(sq)), int(np.argmin(sq))
            if sq[i] - sq[j] <= 1e-14 * target:
                break
            # Row i becomes cos θ rᵢ + sin θ rⱼ with squared norm `target`: with t = tan θ,
            # (sqᵢ − target) + 2 (rᵢ·rⱼ) t + (sqⱼ − target) t² = 0, and since
            # sqᵢ > target > sqⱼ the roots are real and the leading coefficient nonzero.
            dot = float(R[i] @ R[j])
            a2, b2 = sq[i] - target, sq[j] - target
            t = (-dot + np.sqrt(max(dot * dot - a2 * b2, 0.0))) / b2
            cs, sn = 1.0 / np.hypot(1.0, t), t / np.hypot(1.0, t)
            ri, rj = R[i].copy(), R[j].copy()
            R[i], R[j] = cs * ri + sn * rj, -sn * ri + cs * rj
            ci, cj = c[i], c[j]
            c[i], c[j] = cs * ci + sn * cj, -sn * ci + cs * cj
    return HierarchyLevel(R, c.copy(), c.copy())


def solve_hierarchy_daqp(
    levels: Sequence[HierarchyLevel],
    lb: Any = None,
    ub: Any = None,
    hard: HierarchyLevel | None = None,
    n: int | None = None,
    tolerance: float = 1e-6,
    iter_limit: int = 10_000,
) -> np.ndarray:
    """Solve a strict hierarchy of soft constraints in one DAQP call.

    Semantics (DAQP's hierarchical mode, ``daqp.solve`` with ``break_points``,
    ``H = f = None``): level 0 holds the hard bounds ``lb ≤ x ≤ ub`` and the rows
    of ``hard``; then for k = 0, 1, … DAQP minimises the squared norm of level
    k's normalised slacks (each row divided by its norm, see
    :func:`equalize_rows`) subject to every level above holding with the slacks
    it reached; ties within a level and the freedom left after the last level
    go to the minimum-norm ``x`` (its LDP objective is ½‖x‖²). Each slack
    minimisation is regularised against ‖x‖² (DAQP's internal ``rho_soft`` of
    1e-8, not a setting), so a level's residual exceeds its exact optimum a
    little and x is accurate to about 1e-5, not to rounding: against a cascade
    of exact QPs, 4 levels on 8 variables with active bounds, the largest
    difference over 300 random draws was 9e-6 (median 7e-7). Inequality levels
    are weighted by 1/‖aᵢ‖² per row (no :func:`equalize_rows` for them). When
    every degree of freedom is spent DAQP stops early; the remaining levels then
    cannot change x anyway. Use it as a fast path whose result is checked, not
    as an exact reference.

    Level 0 is soft in DAQP too; we raise :class:`InfeasibleError` when its slack
    exceeds ``tolerance`` (the hard constraints cannot hold).

    Args:
        levels: Soft levels, highest priority first.
        lb, ub: Hard bounds on x (±inf or None where free).
        hard: Hard rows (level 0 with the bounds).
        n: Number of variables (needed only when nothing else tells it).
        tolerance: Allowed violation of the hard level.
        iter_limit: DAQP iteration limit.

    Returns:
        x (size n).

    Raises:
        SolverError: DAQP failed (message names the status).
        InfeasibleError: the hard level cannot hold.
    """
    daqp = _require()
    blocks = ([hard] if hard is not None else []) + list(levels)
    if n is None:
        sizes = [blk.A.shape[1] for blk in blocks if blk.A.ndim == 2]
        sizes += [np.size(v) for v in (lb, ub) if v is not None]
        if not sizes:
            raise ShapeError("solve_hierarchy_daqp: pass n, bounds or at least one level")
        n = int(sizes[0])
    if n == 0:
        return np.zeros(0)
    has_box = lb is not None or ub is not None
    lb_arr = np.full(n, -np.inf) if lb is None else np.asarray(lb, dtype=float).reshape(-1)
    ub_arr = np.full(n, np.inf) if ub is None else np.asarray(ub, dtype=float).reshape(-1)
    if lb_arr.size != n or ub_arr.size != n:
        raise ShapeError(f"solve_hierarchy_daqp: lb and ub must have n={n} entries")
    crossed = np.flatnonzero(lb_arr > ub_arr)
    if crossed.size:
        i = int(crossed[0])
        raise InfeasibleError(
            f"daqp hierarchy: bound on x[{i}] has lower {lb_arr[i]:.6g} > upper {ub_arr[i]:.6g}",
            backend="daqp",
            status="crossed bounds",
            level=0,
            conflicting=[f"x[{i}]"],
        )
    rows, upper, lower, breaks = [], [], [], []
    count = n if has_box else 0
    if has_box:
        upper.append(ub_arr)
        lower.append(lb_arr)
    if hard is None:
        breaks.append(count)
    for k, blk in enumerate(blocks):
        A = np.atleast_2d(np.asarray(blk.A, dtype=float))
        if A.shape[1] != n and A.size:
            raise ShapeError(f"hierarchy level {blk.name or k} has {A.shape[1]} columns, not {n}")
        A = A.reshape(-1, n)
        lo = np.asarray(blk.lower, dtype=float).reshape(-1)
        hi = np.asarray(blk.upper, dtype=float).reshape(-1)
        if lo.size != A.shape[0] or hi.size != A.shape[0]:
            raise ShapeError(f"hierarchy level {blk.name or k}: bounds do not match its rows")
        if np.any(np.isnan(A)) or np.any(np.isnan(lo)) or np.any(np.isnan(hi)):
            raise SolverError(f"hierarchy level {blk.name or k} holds NaN", backend="daqp")
        rows.append(A)
        upper.append(hi)
        lower.append(lo)
        count += A.shape[0]
        breaks.append(count)
    # Drop empty levels: DAQP's loop would see a zero-width level.
    bp = np.array(sorted(set(b for b in breaks if b > 0)), dtype=np.intc)
    A_all = np.ascontiguousarray(np.vstack(rows)) if rows else np.zeros((0, n))
    bu = _clip_inf(np.concatenate(upper)) if upper else np.zeros(0)
    bl = _clip_inf(np.concatenate(lower)) if lower else np.zeros(0)
    if bu.size == 0:
        return np.zeros(n)
    sense = np.zeros(bu.size, dtype=np.intc)
    x, _, flag, _ = daqp.solve(
        None, None, A_all, bu, bl, sense, break_points=bp, iter_limit=iter_limit
    )
    if flag < 1:
        raise failure("daqp", _status(flag) + " in hierarchical mode", None, infeasible=flag == -1)
    x = np.array(x, dtype=float)
    # The hard level (bounds + hard rows) is soft inside DAQP: check it held.
    m_hard = hard.A.shape[0] if hard is not None else 0
    n_box = n if has_box else 0
    if n_box + m_hard:
        values = np.concatenate([x[:n_box], A_all[:m_hard] @ x])
        lo, hi = bl[: n_box + m_hard], bu[: n_box + m_hard]
        viol = np.maximum(lo - values, values - hi)
        finite = np.abs(np.concatenate([lo, hi]))
        scale = 1.0 + float(np.max(finite[finite < _INF], initial=0.0))
        if viol.max() > tolerance * scale:
            i = int(np.argmax(viol))
            what = f"x[{i}]" if i < n_box else f"hard row {i - n_box}"
            raise InfeasibleError(
                f"daqp hierarchy: the hard level cannot hold ({what} violated by "
                f"{viol[i]:.3g}); relax the hard constraints or move them to a priority level",
                backend="daqp",
                status="hard level violated",
                level=0,
                conflicting=[what],
            )
    return x
