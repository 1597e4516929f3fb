"""The closed-form laws: strict recursion, the seed's section-7 variant, damping."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from scipy.linalg import null_space

import taskqp as tq

DT = 0.01


def solve_levels(levels, n, method="nullspace", **kw):
    stack = tq.Stack([[tq.LinearTask(A, b)] for A, b in levels])
    return tq.solve(stack, np.zeros(n), DT, method=method, **kw)


def hierarchy_reference(levels, n):
    """Strict priorities by nested least squares on explicit kernel bases (no projectors)."""
    v = np.zeros(n)
    Z = np.eye(n)
    for A, b in levels:
        if Z.shape[1] == 0:
            break
        M = A @ Z
        y, *_ = np.linalg.lstsq(M, b - A @ v, rcond=1e-10)
        v = v + Z @ y
        K = null_space(M, rcond=1e-10)
        Z = Z @ K
    return v


@st.composite
def stacks(draw, max_levels: int = 4):
    n = draw(st.integers(2, 9))
    k = draw(st.integers(1, max_levels))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    levels = []
    for _ in range(k):
        m = draw(st.integers(1, n))
        levels.append((rng.standard_normal((m, n)), rng.standard_normal(m)))
    # Keep the draws away from near-singular blocks, where the truncation at
    # eps would legitimately drop a direction and the exact checks do not apply.
    assume(min(np.linalg.svd(A, compute_uv=False).min() for A, _ in levels) > 1e-2)
    return n, levels


def projected_conditioning(levels, n) -> float:
    """Smallest singular value of each level restricted to the freedom left above it."""
    Z, worst = np.eye(n), np.inf
    for A, _ in levels:
        if Z.shape[1] == 0:
            break
        S = np.linalg.svd(A @ Z, compute_uv=False)
        rank = min(A.shape[0], Z.shape[1])
        worst = min(worst, S[rank - 1])
        Z = Z @ null_space(A @ Z, rcond=1e-10)
    return worst


@given(stacks())
def test_primary_task_met_exactly_when_feasible(case):
    n, levels = case
    A1, b1 = levels[0]
    v = solve_levels(levels, n)
    # A generic m x n Gaussian block with m <= n has full row rank: always feasible.
    np.testing.assert_allclose(A1 @ v, b1, atol=1e-10 * max(1.0, np.abs(b1).max()))


@given(st.integers(0, 2**32 - 1), st.integers(3, 8))
def test_primary_met_when_rank_deficient_but_consistent(seed, n):
    rng = np.random.default_rng(seed)
    A1 = rng.standard_normal((4, 2)) @ rng.standard_normal((2, n))  # rank 2, 4 rows
    b1 = A1 @ rng.standard_normal(n)  # in the range: feasible
    lower = (rng.standard_normal((n, n)), rng.standard_normal(n))
    v = solve_levels([(A1, b1), lower], n)
    np.testing.assert_allclose(A1 @ v, b1, atol=1e-9)


@given(stacks())
def test_recursion_equals_nested_least_squares(case):
    n, levels = case
    assume(projected_conditioning(levels, n) > 1e-2)
    np.testing.assert_allclose(solve_levels(levels, n), hierarchy_reference(levels, n), atol=1e-8)


@given(stacks())
def test_lower_levels_never_change_higher_levels(case):
    """Adding levels below j leaves every ``A_i v`` (i <= j) as it was."""
    n, levels = case
    assume(projected_conditioning(levels, n) > 1e-2)
    for j in range(1, len(levels)):
        v_top = solve_levels(levels[:j], n)
        v_all = solve_levels(levels, n)
        for A, _ in levels[:j]:
            np.testing.assert_allclose(A @ v_all, A @ v_top, atol=1e-9)


@given(stacks())
def test_each_level_met_when_jointly_feasible(case):
    n, levels = case
    assume(projected_conditioning(levels, n) > 1e-2)
    total = 0
    v = solve_levels(levels, n)
    for A, b in levels:
        total += A.shape[0]
        if total > n:
            break
        # generic rows and total rows <= n: every level so far is realisable
        np.testing.assert_allclose(A @ v, b, atol=1e-7 * max(1.0, np.abs(b).max()))


def test_successive_misses_a_feasible_coupled_level():
    """Seed §7 ``v = J1⁺ẋ1 + N1 J2⁺ẋ2`` vs the recursion on coupled rows."""
    J1 = np.array([[1.0, 0.0, 0.0]])
    J2 = np.array([[1.0, 1.0, 0.0]])
    b1, b2 = np.array([0.3]), np.array([1.0])
    rec = solve_levels([(J1, b1), (J2, b2)], 3)
    suc = solve_levels([(J1, b1), (J2, b2)], 3, method="nullspace_successive")
    np.testing.assert_allclose(J1 @ rec, b1, atol=1e-14)
    np.testing.assert_allclose(J2 @ rec, b2, atol=1e-14)  # feasible and realised
    np.testing.assert_allclose(J1 @ suc, b1, atol=1e-14)
    # by hand: J2⁺b2 = (½, ½, 0), N1 keeps (0, ½, 0), so J2 v = 0.3 + 0.5
    np.testing.assert_allclose(suc, [0.3, 0.5, 0.0], atol=1e-14)
    assert abs((J2 @ suc - b2)[0]) > 0.1


@given(st.integers(0, 2**32 - 1), st.integers(4, 9))
def test_successive_differs_when_rows_couple(seed, n):
    rng = np.random.default_rng(seed)
    m1, m2 = rng.integers(1, n // 2 + 1, size=2)
    levels = [
        (rng.standard_normal((m1, n)), rng.standard_normal(m1)),
        (rng.standard_normal((m2, n)), rng.standard_normal(m2)),
    ]
    (A1, b1), (A2, b2) = levels
    assume(projected_conditioning(levels, n) > 1e-2)
    rec = solve_levels(levels, n)
    suc = solve_levels(levels, n, method="nullspace_successive")
    np.testing.assert_allclose(A2 @ rec, b2, atol=1e-8)  # m1 + m2 <= n: feasible, realised
    np.testing.assert_allclose(A1 @ suc, b1, atol=1e-9)  # the first level is still met
    assert np.linalg.norm(A2 @ suc - b2) > 1e-6


@given(st.integers(0, 2**32 - 1), st.integers(3, 9), st.integers(2, 3))
def test_successive_equals_recursion_on_orthogonal_row_spaces(seed, n, k):
    rng = np.random.default_rng(seed)
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    sizes = rng.multinomial(n - k, np.ones(k) / k) + 1  # k blocks, sizes >= 1, sum n
    levels, start = [], 0
    for m in sizes:
        # rows spanned by a private block of orthonormal directions, mixed within the block
        A = rng.standard_normal((m, m)) @ Q[:, start : start + m].T
        levels.append((A, rng.standard_normal(m)))
        start += m
    rec = solve_levels(levels, n)
    suc = solve_levels(levels, n, method="nullspace_successive")
    np.testing.assert_allclose(suc, rec, atol=1e-9)


def test_damping_bounds_velocity_near_singularity(rng):
    U, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    V, _ = np.linalg.qr(rng.standard_normal((5, 5)))
    J = U @ np.diag([1.0, 0.5, 1e-6]) @ V[:, :3].T
    b = U @ np.array([0.0, 0.0, 0.1])  # asks for motion along the nearly singular direction
    lam = 0.05
    v_plain = solve_levels([(J, b)], 5, eps=1e-9)
    v_damped = solve_levels([(J, b)], 5, eps=1e-9, damping=lam)
    assert np.linalg.norm(v_plain) > 1e4  # the undamped law explodes
    assert np.linalg.norm(v_damped) <= np.linalg.norm(b) / (2 * lam) + 1e-12
    expected = J.T @ np.linalg.solve(J @ J.T + lam**2 * np.eye(3), b)
    np.testing.assert_allclose(v_damped, expected, atol=1e-12)


@pytest.mark.parametrize("method", ["nullspace", "nullspace_successive"])
def test_single_level_is_truncated_pinv(rng, method):
    A, b = rng.standard_normal((3, 6)), rng.standard_normal(3)
    np.testing.assert_allclose(
        solve_levels([(A, b)], 6, method=method), tq.truncated_pinv(A) @ b, atol=1e-14
    )
