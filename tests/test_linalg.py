"""Properties of the truncated pseudoinverse and the null-space projector (hypothesis)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import taskqp as tq

TOL = 1e-12


@st.composite
def matrices(draw, rank_deficient: bool = False):
    """``J = U diag(S) Vᵀ`` with singular values either >= 0.1 or exactly 0.

    Keeping every kept singular value well above ``eps`` (1e-4) makes ``J N = 0``
    an identity up to round-off; truncation inside (0, eps] is tested apart.
    """
    m = draw(st.integers(1, 7))
    n = draw(st.integers(1, 9))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    k = min(m, n)
    rank = draw(st.integers(0, k - 1)) if rank_deficient and k > 1 else k
    if rank_deficient and k == 1:
        rank = 0
    U, _ = np.linalg.qr(rng.standard_normal((m, m)))
    V, _ = np.linalg.qr(rng.standard_normal((n, n)))
    S = np.zeros(k)
    S[:rank] = rng.uniform(0.1, 10.0, rank)
    J = U[:, :k] @ np.diag(S) @ V[:, :k].T
    return J, rank


def _check_projector(J: np.ndarray, rank: int) -> None:
    N = tq.nullspace_projector(J)
    n = J.shape[1]
    np.testing.assert_allclose(J @ N, np.zeros_like(J), atol=TOL * max(1.0, np.abs(J).max()))
    np.testing.assert_allclose(N @ N, N, atol=TOL)
    np.testing.assert_allclose(N, N.T, atol=TOL)
    np.testing.assert_allclose(N, tq.nullspace_projector_svd(J), atol=TOL)
    assert round(float(np.trace(N))) == n - rank


@given(matrices())
def test_projector_properties_full_rank(case):
    _check_projector(*case)


@given(matrices(rank_deficient=True))
def test_projector_properties_rank_deficient(case):
    _check_projector(*case)


@given(matrices(rank_deficient=True))
def test_pinv_penrose_conditions(case):
    J, _ = case
    P = tq.truncated_pinv(J)
    scale = max(1.0, np.abs(J).max()) * max(1.0, np.abs(P).max())
    np.testing.assert_allclose(J @ P @ J, J, atol=TOL * scale**2)
    np.testing.assert_allclose(P @ J @ P, P, atol=TOL * scale**2)
    np.testing.assert_allclose((J @ P).T, J @ P, atol=TOL * scale)
    np.testing.assert_allclose((P @ J).T, P @ J, atol=TOL * scale)
    np.testing.assert_allclose(P, np.linalg.pinv(J, rcond=1e-10), atol=1e-10 * scale)


@given(matrices(rank_deficient=True))
def test_nullspace_basis_is_orthonormal_kernel(case):
    J, rank = case
    Z = tq.nullspace_basis(J)
    assert Z.shape == (J.shape[1], J.shape[1] - rank)
    np.testing.assert_allclose(Z.T @ Z, np.eye(Z.shape[1]), atol=TOL)
    np.testing.assert_allclose(J @ Z, np.zeros((J.shape[0], Z.shape[1])), atol=TOL * 10)


@given(st.integers(0, 2**32 - 1), st.floats(1e-9, 9e-5))
def test_truncation_removes_exactly_the_small_directions(seed, small):
    """A singular value below eps is not inverted: J N is exactly the discarded part."""
    rng = np.random.default_rng(seed)
    U, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    V, _ = np.linalg.qr(rng.standard_normal((6, 6)))
    S = np.array([3.0, 0.4, small])
    J = U @ np.diag(S) @ V[:, :3].T
    N = tq.nullspace_projector(J, eps=1e-4)
    discarded = small * np.outer(U[:, 2], V[:, 2])
    np.testing.assert_allclose(J @ N, discarded, atol=TOL)
    np.testing.assert_allclose(N, tq.nullspace_projector_svd(J, eps=1e-4), atol=TOL)
    assert round(float(np.trace(N))) == 4
    # with a threshold below the small value it is kept and the kernel shrinks
    assert round(float(np.trace(tq.nullspace_projector(J, eps=small / 10)))) == 3


@given(matrices(rank_deficient=True), st.floats(1e-3, 1.0))
def test_damped_pinv_formula_and_bound(case, lam):
    J, _ = case
    D = tq.damped_pinv(J, lam)
    m = J.shape[0]
    np.testing.assert_allclose(D, J.T @ np.linalg.inv(J @ J.T + lam**2 * np.eye(m)), atol=1e-9)
    assert np.linalg.norm(D, 2) <= 1.0 / (2.0 * lam) + 1e-12


def test_empty_rows_give_identity_projector():
    J = np.zeros((0, 4))
    np.testing.assert_allclose(tq.nullspace_projector(J), np.eye(4))
    np.testing.assert_allclose(tq.nullspace_projector_svd(J), np.eye(4))
    assert tq.truncated_pinv(J).shape == (4, 0)


@pytest.mark.parametrize(
    "shape", [(3, 7), (12, 38), (18, 23), (32, 6), (32, 38), (5, 60), (60, 50)]
)
@pytest.mark.parametrize("full", [False, True])
def test_svd_factors_and_shapes(shape, full):
    """``linalg.svd`` (LAPACK directly for small, numpy for large) against numpy's SVD."""
    rng = np.random.default_rng(sum(shape))
    J = rng.standard_normal(shape)
    J[-1] = J[0]  # a dependent row: the rank-deficient case the truncation is for
    m, n = shape
    k = min(m, n)
    U, S, V = tq.linalg.svd(J, full_matrices=full)
    assert U.shape == ((m, m) if full else (m, k)) and V.shape == ((n, n) if full else (n, k))
    np.testing.assert_allclose(U[:, :k] * S @ V[:, :k].T, J, atol=1e-12)
    np.testing.assert_allclose(U.T @ U, np.eye(U.shape[1]), atol=1e-12)
    np.testing.assert_allclose(V.T @ V, np.eye(V.shape[1]), atol=1e-12)
    np.testing.assert_allclose(S, np.linalg.svd(J, compute_uv=False), rtol=1e-12, atol=1e-12)
