"""Truncated-SVD pseudoinverse, null-space projectors and bases.

Writing ``V diag(1/σ) Uᵀ`` with the factors of a *full* SVD only gives
matching shapes when J is square (it raises on a 6x3 or 3x7 J). Here the thin
SVD is used, so any m x n matrix works: ``J⁺ = V_p Σ_p⁻¹ U_pᵀ`` over the p
singular values above ``eps``.
"""

from __future__ import annotations

import numpy as np

from ._lapack import lapack
from ._validation import plain
from .exceptions import InvalidInputError

DEFAULT_EPS = 1e-4

_LWORK: dict[tuple[int, int, int], int] = {}

#: Sizes up to which scipy's LAPACK ``gesvd`` is called directly. Beyond them
#: numpy's SVD (``gesdd``, divide and conquer) is as fast or faster, and it runs
#: on numpy's own BLAS: scipy's BLAS threads, left spinning after an SVD with a
#: 100 x 100 factor, slowed the 100-joint cascade's numpy products six-fold on
#: two cores.
_GESVD_MAX_SIDE = 24
_GESVD_MAX_LONG_SIDE = 48


def svd(J: np.ndarray, full_matrices: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(U, S, V)`` with ``J = U diag(S) Vᵀ`` (thin, or U and V square with ``full_matrices``).

    For the small levels of a task stack: LAPACK's QR-iteration SVD
    (``gesvd``) on ``Jᵀ`` — ``J``'s own memory in the column order LAPACK
    reads, so no copy, and its left vectors are ``V`` — with its preferred
    workspace (queried once per shape), 1.1-1.6x faster than
    ``np.linalg.svd`` at those sizes. Larger matrices, and the rare case where
    LAPACK does not converge, go to ``np.linalg.svd`` (which raises if it fails too).
    """
    n, m = J.T.shape
    if min(n, m) <= _GESVD_MAX_SIDE and max(n, m) <= _GESVD_MAX_LONG_SIDE:
        full = int(bool(full_matrices))
        key = (n, m, full)
        lapack_ = lapack()
        lwork = _LWORK.get(key)
        if lwork is None:
            query = lapack_.dgesvd_lwork(n, m, compute_uv=1, full_matrices=full)
            lwork = _LWORK[key] = max(1, int(query[0]))
        V, S, Ut, info = lapack_.dgesvd(J.T, full_matrices=full, lwork=lwork)
        if info == 0:
            return Ut.T, S, V
    U, S, Vt = np.linalg.svd(J, full_matrices=bool(full_matrices))
    return U, S, Vt.T


def _check_eps(eps: float) -> float:
    eps = float(eps)
    if not np.isfinite(eps) or eps < 0.0:
        raise InvalidInputError(
            f"eps (singular-value threshold) must be finite and >= 0, got {plain(eps)}"
        )
    return eps


def _as_matrix(J: np.ndarray) -> np.ndarray:
    J = np.asarray(J, dtype=float)
    if J.ndim != 2:
        raise InvalidInputError(f"expected a 2-D matrix, got shape {J.shape}")
    if not np.all(np.isfinite(J)):
        raise InvalidInputError("matrix holds NaN or inf")
    return J


def truncated_svd(
    J: np.ndarray, eps: float = DEFAULT_EPS
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Thin SVD keeping singular values strictly above ``eps``.

    Returns:
        ``(U_p, S_p, V_p)`` with ``J ≈ U_p diag(S_p) V_pᵀ``; V_p is n x p.
    """
    J = _as_matrix(J)
    eps = _check_eps(eps)
    if J.size == 0:
        return np.zeros((J.shape[0], 0)), np.zeros(0), np.zeros((J.shape[1], 0))
    U, S, V = svd(J)
    keep = S > eps
    return U[:, keep], S[keep], V[:, keep]


def truncated_pinv(J: np.ndarray, eps: float = DEFAULT_EPS) -> np.ndarray:
    """Pseudoinverse inverting only singular values above ``eps`` (truncated SVD), n x m."""
    U, S, V = truncated_svd(J, eps)
    return (V / S) @ U.T


def damped_pinv(J: np.ndarray, damping: float) -> np.ndarray:
    """Damped least-squares (Levenberg–Marquardt) inverse ``Jᵀ (J Jᵀ + λ² I)⁻¹``.

    Each singular value σ is inverted as σ / (σ² + λ²): bounded by 1/(2λ) near
    a singularity, at the price of a tracking error where σ is small.
    """
    J = _as_matrix(J)
    lam = float(damping)
    if not np.isfinite(lam) or lam < 0.0:
        raise InvalidInputError(f"damping must be finite and >= 0, got {plain(damping)}")
    if J.size == 0:
        return np.zeros((J.shape[1], J.shape[0]))
    U, S, V = svd(J)
    return (V * (S / (S * S + lam * lam))) @ U.T


def nullspace_projector(J: np.ndarray, eps: float = DEFAULT_EPS) -> np.ndarray:
    """``N = I − J⁺J`` with the truncated pseudoinverse (n x n)."""
    J = _as_matrix(J)
    return np.eye(J.shape[1]) - truncated_pinv(J, eps) @ J


def nullspace_basis(J: np.ndarray, eps: float = DEFAULT_EPS) -> np.ndarray:
    """Orthonormal basis (n x (n − p)) of the directions not retained by the truncation."""
    J = _as_matrix(J)
    n = J.shape[1]
    if J.shape[0] == 0:
        return np.eye(n)
    _, S, V = svd(J, full_matrices=True)
    p = int(np.count_nonzero(S > _check_eps(eps)))
    return V[:, p:]


def nullspace_projector_svd(J: np.ndarray, eps: float = DEFAULT_EPS) -> np.ndarray:
    """The projector's SVD form ``Σ_{i>p} v̂ᵢ v̂ᵢᵀ`` (equals :func:`nullspace_projector`)."""
    Z = nullspace_basis(J, eps)
    return Z @ Z.T
