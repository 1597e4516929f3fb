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

from ..linalg import svd


@dataclass
class LevelBasis:
    """``B = Z Q`` (n x r) with the level's p directions first, and its objective there."""

    B: np.ndarray
    p: int
    h_p: np.ndarray  # diagonal of the level's Hessian in those p directions
    g_p: np.ndarray  # p
    t_p: np.ndarray  # unconstrained minimiser (p)
    scale: float  # largest curvature of the level (for the regulariser)


def level_basis(
    M: np.ndarray, c: np.ndarray, Z: np.ndarray | None, eps: float, lam2: float = 0.0
) -> LevelBasis:
    """Split the freedom ``Z`` (n x r; None: identity) by ``M = A Z`` (m x r), ``c = b − A v*``."""
    # V must be square (r x r); U only needs its first p columns, so a tall M skips the rest.
    U, S, V = svd(M, full_matrices=M.shape[0] < M.shape[1])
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
