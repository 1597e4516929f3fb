"""DAQP's hierarchical mode: a strict hierarchy of soft constraints in one call.

:func:`solve_hierarchy_daqp` runs it; :class:`HierarchyLevel` is one level of
rows; :func:`equalize_rows` rewrites a weighted equality level so that DAQP's
per-row normalisation minimises the intended weighted residual. Used by
:class:`~taskqp.formulations.lexicographic_daqp.DaqpHierarchy`
(``native_hierarchy=True``). Pitfall of daqp 0.11 dealt with here:
``f = zeros`` in the hierarchical call returns exitflag -8 (we pass ``f=None``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._validation import first_crossed
from ..exceptions import InfeasibleError, ShapeError, SolverError
from . import _daqp_arrays as daqp_arrays
from .errors import failure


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

    def __post_init__(self) -> None:
        # One row may be given as a 1-D array; every count of rows and columns
        # (the hard level's row count above all) reads A as 2-D.
        self.A = np.atleast_2d(np.asarray(self.A, dtype=float))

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
    daqp = daqp_arrays.require()
    blocks = ([hard] if hard is not None else []) + list(levels)
    n = _variable_count(blocks, lb, ub) if n is None else n
    if n == 0:
        return np.zeros(0)
    has_box = lb is not None or ub is not None
    lb_arr, ub_arr = _hard_bounds(n, lb, ub)
    A_all, bu, bl, bp = _stack_levels(blocks, n, (lb_arr, ub_arr) if has_box else None, hard)
    if bu.size == 0:
        return np.zeros(n)
    sense = np.zeros(bu.size, dtype=np.intc)
    x, _, flag, _ = daqp.solve(
        None, None, A_all, bu, bl, sense, break_points=bp, iter_limit=iter_limit
    )
    if flag < 1:
        raise failure(
            "daqp", daqp_arrays.status(flag) + " in hierarchical mode", None, infeasible=flag == -1
        )
    x = np.array(x, dtype=float)
    # The hard level (bounds + hard rows) is soft inside DAQP: check it held.
    m_hard = hard.A.shape[0] if hard is not None else 0
    n_box = n if has_box else 0
    _check_hard_level(
        x, A_all[:m_hard], bl[: n_box + m_hard], bu[: n_box + m_hard], n_box, tolerance
    )
    return x


def _variable_count(blocks: Sequence[HierarchyLevel], lb: Any, ub: Any) -> int:
    """n from the first level with 2-D rows, else from the bounds."""
    sizes = [blk.A.shape[1] for blk in blocks if blk.A.ndim == 2]
    sizes += [np.size(v) for v in (lb, ub) if v is not None]
    if not sizes:
        raise ShapeError("solve_hierarchy_daqp: pass n, bounds or at least one level")
    return int(sizes[0])


def _hard_bounds(n: int, lb: Any, ub: Any) -> tuple[np.ndarray, np.ndarray]:
    """``lb`` and ``ub`` as n-vectors (±inf where None), checked for size and crossing."""
    lb_arr = np.full(n, -np.inf) if lb is None else np.asarray(lb, dtype=float).reshape(-1)
    ub_arr = np.full(n, np.inf) if ub is None else np.asarray(ub, dtype=float).reshape(-1)
    if lb_arr.size != n or ub_arr.size != n:
        raise ShapeError(f"solve_hierarchy_daqp: lb and ub must have n={n} entries")
    i = first_crossed(lb_arr, ub_arr)
    if i is not None:
        raise InfeasibleError(
            f"daqp hierarchy: bound on x[{i}] has lower {lb_arr[i]:.6g} > upper {ub_arr[i]:.6g}",
            backend="daqp",
            status="crossed bounds",
            level=0,
            conflicting=[f"x[{i}]"],
        )
    return lb_arr, ub_arr


def _stack_levels(
    blocks: Sequence[HierarchyLevel],
    n: int,
    box: tuple[np.ndarray, np.ndarray] | None,
    hard: HierarchyLevel | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """DAQP's hierarchical input: rows ``A``, upper and lower sides, and break points.

    DAQP reads the first n entries of the sides as bounds on x, so the box goes
    first; ``blocks`` starts with ``hard`` when there is one.
    """
    rows, upper, lower, breaks = [], [], [], []
    count = n if box is not None else 0
    if box is not None:
        upper.append(box[1])
        lower.append(box[0])
    if hard is None:
        # The box alone is level 0; with hard rows, level 0 ends after them instead.
        breaks.append(count)
    for k, blk in enumerate(blocks):
        A, lo, hi = _level_rows(blk, k, n)
        rows.append(A)
        upper.append(hi)
        lower.append(lo)
        count += A.shape[0]
        breaks.append(count)
    # Drop empty levels: DAQP's loop would see a zero-width level.
    bp = np.array(sorted(set(b for b in breaks if b > 0)), dtype=np.intc)
    A_all = np.ascontiguousarray(np.vstack(rows)) if rows else np.zeros((0, n))
    bu = daqp_arrays.clip_inf(np.concatenate(upper)) if upper else np.zeros(0)
    bl = daqp_arrays.clip_inf(np.concatenate(lower)) if lower else np.zeros(0)
    return A_all, bu, bl, bp


def _level_rows(blk: HierarchyLevel, k: int, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Level ``k``'s rows and both sides as float arrays, checked against n and for NaN."""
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
    return A, lo, hi


def _check_hard_level(
    x: np.ndarray,
    A_hard: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    n_box: int,
    tolerance: float,
) -> None:
    """Raise InfeasibleError when the box (first n_box of x) or hard rows are violated.

    ``tolerance`` is relative to 1 + the largest finite side, so rounding on
    large right-hand sides does not count as a violation.
    """
    if not lo.size:
        return
    values = np.concatenate([x[:n_box], A_hard @ x])
    viol = np.maximum(lo - values, values - hi)
    finite = np.abs(np.concatenate([lo, hi]))
    scale = 1.0 + float(np.max(finite[finite < daqp_arrays.INF], initial=0.0))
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
