"""One level's split of the remaining freedom: its own directions and what it leaves.

Given ``M = A Z`` (the level's weighted rows in the coordinates of the freedom
``Z``) and ``c = b − A v*``, find an orthonormal change of coordinates ``Q``
(r x r) whose first p columns span the level's retained row space and the rest
its null space, the level's objective in those coordinates
(``½ t_pᵀ diag(h_p) t_p + g_pᵀ t_p``) and its unconstrained minimiser ``t_p``.

The split is the thin-to-full SVD ``M = U S Vᵀ`` keeping ``σ > eps`` —
exactly the closed form's truncation — so that with nothing active the
cascade reproduces the closed-form recursion; ``h_p = σ² + λ²``.
(A pivoted QR through LAPACK was tried: with its rank checks it was no
faster than the SVD at the sizes of a humanoid's levels.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg.lapack import dgesvd as _dgesvd
from scipy.linalg.lapack import dgesvd_lwork as _dgesvd_lwork

_LWORK: dict[tuple[int, int], int] = {}


@dataclass
class LevelBasis:
    """``B = Z Q`` (n x r) with the level's p directions first, and its objective there."""

    B: np.ndarray
    p: int
    h_p: np.ndarray  # diagonal of the level's Hessian in those p directions
    g_p: np.ndarray  # p
    t_p: np.ndarray  # unconstrained minimiser (p)
    scale: float  # largest curvature of the level (for the regulariser)


def full_svd(M: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(U, S, V)`` with ``M = U diag(S) Vᵀ``, U (m x m) and V (r x r) square orthogonal.

    LAPACK's QR-iteration SVD (``gesvd``) beats numpy's divide-and-conquer
    (``gesdd``) by up to 1.6x at a level's sizes (3-40 rows, 6-40 columns),
    and ``Mᵀ`` is ``M``'s own memory in the column order LAPACK reads, so the
    transpose costs no copy and its left vectors are ``V``.
    """
    r, m = M.T.shape
    lwork = _LWORK.get((r, m))
    if lwork is None:  # LAPACK's preferred workspace (scipy's default is its minimum)
        lwork = _LWORK[(r, m)] = max(1, int(_dgesvd_lwork(r, m, compute_uv=1, full_matrices=1)[0]))
    V, S, Ut, info = _dgesvd(M.T, full_matrices=1, lwork=lwork)
    if info != 0:  # did not converge: numpy raises LinAlgError if it fails too
        U, S, Vt = np.linalg.svd(M, full_matrices=True)
        return U, S, Vt.T
    return Ut.T, S, V


def level_basis(
    M: np.ndarray, c: np.ndarray, Z: np.ndarray | None, eps: float, lam2: float = 0.0
) -> LevelBasis:
    """Split the freedom ``Z`` (n x r; None: identity) by ``M = A Z`` (m x r), ``c = b − A v*``."""
    U, S, V = full_svd(M)
    p = int(np.count_nonzero(S > eps))
    Sp = S[:p]
    rhs = U[:, :p].T @ c
    h_p = Sp * Sp + lam2
    return LevelBasis(
        V if Z is None else Z @ V,
        p,
        h_p,
        -Sp * rhs,
        Sp * rhs / h_p,
        float(Sp[0] * Sp[0]) if p else 1.0,
    )
