"""A level QP's rows: every hard row and bound in the level's coordinates, rounding above forgiven.

For ``v = v* + B x`` (``B`` the freedom the levels above leave, then the
level's slack columns), the box, the hard rows and the inequality rows kept so
far become rows ``lo ≤ C x ≤ hi``. Overshoots of a side that the accepted QPs
above left in ``v*`` are forgiven (:func:`row_slop`, :func:`keep_zero_feasible`)
and rows the level cannot move are dropped (:func:`prune`).
"""

from __future__ import annotations

import numpy as np

from .cascade_state import CascadeState

_largest = np.maximum.reduce

Rows = tuple[np.ndarray | None, np.ndarray | None, np.ndarray | None]


def row_norms(C: np.ndarray) -> np.ndarray:
    return np.sqrt(np.add.reduce(C * C, axis=1))


def row_slop(state: CascadeState, norms: np.ndarray, tolerance: float) -> np.ndarray:
    """Overshoot of each row that counts as rounding of the levels above.

    The backend's ``tolerance`` per unit row norm (what
    ``backends.checks.verify`` accepts), and at least what the accepted QPs
    above actually left (``state.rounding``).
    """
    base = max(1e-9, tolerance) * state.scale
    return np.maximum(base * np.maximum(norms, 1.0), 1.01 * state.rounding)


def constraints_in(
    state: CascadeState,
    B: np.ndarray,
    tolerance: float,
    Ai: np.ndarray | None = None,
    li: np.ndarray | None = None,
    ui: np.ndarray | None = None,
) -> Rows:
    """Every hard row in the coordinates ``x`` of ``v = v* + B x`` (then slack columns).

    The box and the inequality rows kept so far, plus, when given, the level's
    own rows ``li ≤ Ai v − s ≤ ui`` with their slacks ``s``; rounding overshoot
    within the backend's ``tolerance`` forgiven and immovable rows pruned.
    ``(None, None, None)`` when nothing constrains ``x``.
    """
    hard, v = state.hard, state.v
    r = B.shape[1]
    mi = 0 if Ai is None else Ai.shape[0]
    bounded, lb, ub = hard.bounded_box()
    nb, nc = bounded.size, hard.C.shape[0]
    m = nb + nc + mi
    if m == 0:
        return None, None, None
    # One block filled in place: the slack columns are zero except the level's -I.
    C = np.zeros((m, r + mi)) if mi else np.empty((m, r))
    lo, hi = np.empty(m), np.empty(m)
    if nb:
        v_b = v[bounded]
        C[:nb, :r] = B[bounded]
        np.subtract(lb, v_b, out=lo[:nb])
        np.subtract(ub, v_b, out=hi[:nb])
    if nc:
        Cv = hard.C @ v
        C[nb : nb + nc, :r] = hard.C @ B
        np.subtract(hard.l, Cv, out=lo[nb : nb + nc])
        np.subtract(hard.u, Cv, out=hi[nb : nb + nc])
    if mi:  # then Ai, li and ui are given
        Av = Ai @ v  # type: ignore[operator]
        start = nb + nc
        C[start:, :r] = Ai @ B  # type: ignore[operator]
        C[start:, r:].flat[:: mi + 1] = -1.0
        np.subtract(li, Av, out=lo[start:])  # type: ignore[arg-type]
        np.subtract(ui, Av, out=hi[start:])  # type: ignore[arg-type]
    norms = row_norms(C)
    keep_zero_feasible(lo, hi, row_slop(state, norms, tolerance))
    return prune(C, lo, hi, norms, nb)


def keep_zero_feasible(lo: np.ndarray, hi: np.ndarray, slop: np.ndarray) -> None:
    """Widen ``lo ≤ C x ≤ hi`` in place: ``x = 0`` stays feasible when ``v*`` is past by rounding.

    A higher level's QP may leave ``v*`` past a bound it made active by the
    backend's rounding (1e-16 for daqp, 1e-12 for quadprog); with little
    freedom left, two such rows can then exclude every ``x`` and an exact
    solver reports the next level infeasible. Only overshoots up to ``slop``
    (per row) are forgiven: a bound ``v*`` really breaks (a joint outside its range
    before the first QP) is kept, and the final check still bounds the result.
    """
    # lo in (0, slop] becomes 0; lo <= 0 is unchanged by the minimum; lo > slop is kept.
    np.minimum(lo, 0.0, out=lo, where=lo <= slop)
    np.maximum(hi, 0.0, out=hi, where=hi >= -slop)


def prune(
    C: np.ndarray, lo: np.ndarray, hi: np.ndarray, norms: np.ndarray, n_bounded: int = 0
) -> Rows:
    """Drop rows this level cannot move (``‖Cᵢ‖ ≈ 0``) and rows with no finite side.

    A bound made active above and lying wholly in the directions the levels
    above fixed shows up as a numerically zero row; active-set solvers (quadprog)
    can fail on such degenerate rows. Such a row is kept only if ``x = 0``
    breaks it, so a real inconsistency still reaches the solver.
    """
    if not norms.size:
        return None, None, None
    floor = 1e-10 * (1.0 + float(_largest(norms)))
    keep = norms > floor  # movable
    keep |= lo > 0.0  # broken: kept whether movable or not
    keep |= hi < 0.0
    if n_bounded < lo.size:  # the first n_bounded rows have a finite side by construction
        keep[n_bounded:] &= np.isfinite(lo[n_bounded:]) | np.isfinite(hi[n_bounded:])
    if keep.all():
        return C, lo, hi
    if not keep.any():
        return None, None, None
    return C[keep], lo[keep], hi[keep]
