"""Seed-notes parity: taskqp reproduces every code example of the seed to 1e-12.

The reference formulas below are written out here, independently of taskqp,
from the seed's equations (77, 79-85, A-C). One deliberate change: the seed's
``truncated_pinv`` takes a *full* SVD and forms ``Vt.T @ diag(S_inv) @ U.T``,
whose shapes only match for a square J (it raises on the seed's own 6x3
examples and on any 3x7 one). The reference here uses the thin SVD, which is
the same pseudoinverse for square J (checked below) and defined for any shape.
"""

from __future__ import annotations

import numpy as np
import pytest

import taskqp as tq

TOL = 1e-12
DT = 0.01  # LinearTask and GradientTask rows do not depend on dt


# ---------------------------------------------------------------- references
def seed_pinv_full_svd(J, eps=1e-4):
    """The seed's code as printed: only valid when J is square."""
    U, S, Vt = np.linalg.svd(J)
    S_inv = np.array([1 / s if s > eps else 0 for s in S])
    return Vt.T @ np.diag(S_inv) @ U.T


def ref_pinv(J, eps=1e-4):
    """Rectangular fix of the seed's truncated pseudoinverse (thin SVD)."""
    U, S, Vt = np.linalg.svd(J, full_matrices=False)
    S_inv = np.array([1 / s if s > eps else 0.0 for s in S])
    return Vt.T @ np.diag(S_inv) @ U.T


def ref_grad_joint_limit(theta, theta_c, theta_min, theta_max):
    c = 1.0 / (theta_max - theta_min) ** 2
    return 2 * c * (theta - theta_c)


def ref_eq77(J, x_dot, z, eps):
    Jp = ref_pinv(J, eps)
    N = np.eye(J.shape[1]) - Jp @ J
    return Jp @ x_dot + N @ z, N


def ref_eq81(J, x_dot, theta, theta_c, theta_min, theta_max, alpha):
    Jp = ref_pinv(J)
    N = np.eye(J.shape[1]) - Jp @ J
    return Jp @ x_dot - alpha * N @ ref_grad_joint_limit(theta, theta_c, theta_min, theta_max)


def ref_eq85(J, x_dot, theta, theta_ref, alpha, W=None):
    Jp = ref_pinv(J)
    N = np.eye(J.shape[1]) - Jp @ J
    W = np.eye(J.shape[1]) if W is None else W
    return Jp @ x_dot - alpha * N @ W @ (theta - theta_ref)


def ref_eqC(J, x_dot, theta, theta_c, theta_min, theta_max, theta_ref, w_joint, w_posture, alpha):
    Jp = ref_pinv(J)
    N = np.eye(J.shape[1]) - Jp @ J
    grad = w_joint * ref_grad_joint_limit(theta, theta_c, theta_min, theta_max)
    grad = grad + w_posture * (theta - theta_ref)
    return Jp @ x_dot - alpha * N @ grad


def ref_manipulability(J):
    return np.sqrt(np.linalg.det(J @ J.T))


def ref_manipulability_gradient(J_func, theta, delta=1e-5):
    """Seed's forward differences of w."""
    w0 = ref_manipulability(J_func(theta))
    grad = np.zeros_like(theta)
    for i in range(len(theta)):
        pert = theta.copy()
        pert[i] += delta
        grad[i] = (ref_manipulability(J_func(pert)) - w0) / delta
    return grad


def ref_eq82(J_func, theta, x_dot, alpha):
    J = J_func(theta)
    Jp = ref_pinv(J)
    N = np.eye(J.shape[1]) - Jp @ J
    z = alpha * ref_manipulability_gradient(J_func, theta)  # minimise −w: move along +∇w
    return Jp @ x_dot + N @ z


def jacobian_2r(theta, L1=1.0, L2=1.0):
    t1, t2 = theta
    return np.array(
        [
            [-L1 * np.sin(t1) - L2 * np.sin(t1 + t2), -L2 * np.sin(t1 + t2)],
            [L1 * np.cos(t1) + L2 * np.cos(t1 + t2), L2 * np.cos(t1 + t2)],
        ]
    )


def jacobian_planar(theta, lengths):
    """x, y Jacobian of a planar revolute chain (the redundant cousin of the 2R arm)."""
    angles = np.cumsum(theta)
    J = np.zeros((2, len(theta)))
    for i in range(len(theta)):
        J[0, i] = -np.sum(lengths[i:] * np.sin(angles[i:]))
        J[1, i] = np.sum(lengths[i:] * np.cos(angles[i:]))
    return J


# ------------------------------------------------------------------ helpers
def nullspace_solve(J, x_dot, low_task, q, eps=1e-4):
    stack = tq.Stack([[tq.LinearTask(J, x_dot)], [low_task]])
    return tq.solve(stack, q, DT, method="nullspace", eps=eps)


def random_case(rng, m, n):
    theta_min = -rng.uniform(1.0, 2.0, n)
    theta_max = rng.uniform(1.0, 2.0, n)
    theta = rng.uniform(theta_min, theta_max)
    return rng.standard_normal((m, n)), rng.standard_normal(m), theta, theta_min, theta_max


def assert_close(a, b, tol=TOL):
    np.testing.assert_allclose(a, b, rtol=0, atol=tol)


SHAPES = [(6, 3), (3, 7), (2, 5), (6, 7), (4, 4)]


# --------------------------------------------------------- truncated pinv
@pytest.mark.parametrize("shape", SHAPES)
def test_truncated_pinv_matches_reference(rng, shape):
    J = rng.standard_normal(shape)
    assert_close(tq.truncated_pinv(J), ref_pinv(J))
    assert_close(tq.truncated_pinv(J, eps=1e-3), ref_pinv(J, 1e-3))


def test_truncated_pinv_truncates_small_singular_values(rng):
    U, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    V, _ = np.linalg.qr(rng.standard_normal((7, 7)))
    S = np.array([2.0, 0.5, 1e-6])  # the last one is below eps = 1e-4
    J = U @ np.diag(S) @ V[:, :3].T
    got = tq.truncated_pinv(J)
    assert_close(got, ref_pinv(J))
    expected = V[:, :2] @ np.diag(1 / S[:2]) @ U[:, :2].T
    assert_close(got, expected)
    assert np.linalg.matrix_rank(got, tol=1e-9) == 2


def test_seed_full_svd_pinv_is_square_only(rng):
    J = rng.standard_normal((4, 4))
    assert_close(seed_pinv_full_svd(J), ref_pinv(J))
    assert_close(tq.truncated_pinv(J), seed_pinv_full_svd(J))
    with pytest.raises(ValueError):  # the seed's printed code on its own 6x3 example
        seed_pinv_full_svd(rng.standard_normal((6, 3)))
    with pytest.raises(ValueError):
        seed_pinv_full_svd(rng.standard_normal((3, 7)))


# ------------------------------------------------------- eq. 77: general solution
@pytest.mark.parametrize("shape", SHAPES)
def test_eq77_general_solution(rng, shape):
    m, n = shape
    J, x_dot, theta, _, _ = random_case(rng, m, n)
    z = rng.standard_normal(n)
    expected, N = ref_eq77(J, x_dot, z, eps=1e-3)
    got = nullspace_solve(J, x_dot, tq.LinearTask(np.eye(n), z), theta, eps=1e-3)
    assert_close(got, expected)
    assert_close(tq.nullspace_projector(J, eps=1e-3), N)
    if m < n:
        assert np.linalg.norm(N @ z) > 1e-2


# --------------------------------------------------- eq. 81: joint-limit avoidance
def test_eq81_seed_example_6x3(rng):
    theta = np.array([0.5, -0.9, 1.1])
    theta_min, theta_max = np.full(3, -1.5), np.full(3, 1.5)
    theta_c = np.zeros(3)
    J = rng.standard_normal((6, 3))
    x_dot = np.array([0.05, 0, 0, 0, 0, 0])
    expected = ref_eq81(J, x_dot, theta, theta_c, theta_min, theta_max, alpha=0.2)
    cost = tq.JointLimitCost(theta_min, theta_max, theta_c)
    got = nullspace_solve(J, x_dot, tq.GradientTask([(1.0, cost)], alpha=0.2), theta)
    assert_close(got, expected)
    # Over-determined: the null space is empty, so the secondary term vanishes.
    assert_close(got, ref_pinv(J) @ x_dot)


@pytest.mark.parametrize("shape", [(3, 7), (2, 5), (6, 7)])
def test_eq81_redundant(rng, shape):
    J, x_dot, theta, theta_min, theta_max = random_case(rng, *shape)
    theta_c = 0.5 * (theta_min + theta_max)
    cost = tq.JointLimitCost(theta_min, theta_max)  # centre defaults to mid-range
    assert_close(
        cost.gradient(tq.JointSpaceConfiguration(theta)),
        ref_grad_joint_limit(theta, theta_c, theta_min, theta_max),
    )
    expected = ref_eq81(J, x_dot, theta, theta_c, theta_min, theta_max, alpha=0.1)
    got = nullspace_solve(J, x_dot, tq.GradientTask([(1.0, cost)], alpha=0.1), theta)
    assert_close(got, expected)
    secondary = got - ref_pinv(J) @ x_dot
    assert np.linalg.norm(secondary) > 1e-3
    assert_close(J @ secondary, np.zeros(shape[0]), tol=1e-12)


# ---------------------------------------------------------- eq. 85: posture
def test_eq85_seed_example_6x3(rng):
    theta = np.array([0.8, 0.2, -0.4])
    theta_ref = np.zeros(3)
    J = rng.standard_normal((6, 3))
    x_dot = np.array([0.05, 0.0, 0.0, 0, 0, 0])
    expected = ref_eq85(J, x_dot, theta, theta_ref, alpha=0.2)
    task = tq.GradientTask([(1.0, tq.PostureCost(theta_ref))], alpha=0.2)
    assert_close(nullspace_solve(J, x_dot, task, theta), expected)


@pytest.mark.parametrize("shape", [(3, 7), (2, 4)])
def test_eq85_redundant_with_weights(rng, shape):
    m, n = shape
    J, x_dot, theta, _, _ = random_case(rng, m, n)
    theta_ref = rng.uniform(-0.5, 0.5, n)
    W = np.diag(rng.uniform(0.1, 2.0, n))
    expected = ref_eq85(J, x_dot, theta, theta_ref, alpha=0.3, W=W)
    cost = tq.PostureCost(theta_ref, W=W)
    assert_close(cost.gradient(tq.JointSpaceConfiguration(theta)), W @ (theta - theta_ref))
    got = nullspace_solve(J, x_dot, tq.GradientTask([(1.0, cost)], alpha=0.3), theta)
    assert_close(got, expected)
    assert np.linalg.norm(got - ref_pinv(J) @ x_dot) > 1e-3


# --------------------------------------------- eq. C: joint limits + posture
def test_eqC_seed_example_6x3(rng):
    theta = np.array([0.8, -1.0, 0.5])
    theta_min = np.array([-1.5, -1.0, -1.0])
    theta_max = np.array([1.5, 1.5, 1.5])
    theta_c = (theta_max + theta_min) / 2
    theta_ref = np.zeros(3)
    x_dot = np.array([0.05, 0, 0, 0, 0, 0])
    J = rng.standard_normal((6, 3))
    expected = ref_eqC(J, x_dot, theta, theta_c, theta_min, theta_max, theta_ref, 1.0, 0.3, 0.2)
    task = tq.GradientTask(
        [(1.0, tq.JointLimitCost(theta_min, theta_max, theta_c)), (0.3, tq.PostureCost(theta_ref))],
        alpha=0.2,
    )
    assert_close(nullspace_solve(J, x_dot, task, theta), expected)


@pytest.mark.parametrize("seed", range(5))
def test_eqC_redundant_3x7(seed):
    rng = np.random.default_rng(seed)
    J, x_dot, theta, theta_min, theta_max = random_case(rng, 3, 7)
    theta_c = (theta_max + theta_min) / 2
    theta_ref = rng.uniform(-0.3, 0.3, 7)
    w_joint, w_posture, alpha = 1.0, 0.3, 0.2
    expected = ref_eqC(
        J, x_dot, theta, theta_c, theta_min, theta_max, theta_ref, w_joint, w_posture, alpha
    )
    task = tq.GradientTask(
        [
            (w_joint, tq.JointLimitCost(theta_min, theta_max)),
            (w_posture, tq.PostureCost(theta_ref)),
        ],
        alpha=alpha,
    )
    got = nullspace_solve(J, x_dot, task, theta)
    assert_close(got, expected)
    secondary = got - ref_pinv(J) @ x_dot
    assert np.linalg.norm(secondary) > 1e-3
    assert_close(J @ got, x_dot)  # full row rank: primary met exactly


def test_eqC_with_truncated_singular_direction(rng):
    """A 3x7 J of rank 2 above eps: truncation widens the null space; parity holds."""
    U, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    V, _ = np.linalg.qr(rng.standard_normal((7, 7)))
    J = U @ np.diag([1.5, 0.7, 1e-7]) @ V[:, :3].T
    _, x_dot, theta, theta_min, theta_max = random_case(rng, 3, 7)
    theta_c = (theta_max + theta_min) / 2
    expected = ref_eqC(J, x_dot, theta, theta_c, theta_min, theta_max, np.zeros(7), 1.0, 0.3, 0.2)
    task = tq.GradientTask(
        [(1.0, tq.JointLimitCost(theta_min, theta_max)), (0.3, tq.PostureCost(np.zeros(7)))],
        alpha=0.2,
    )
    assert_close(nullspace_solve(J, x_dot, task, theta), expected)


# ------------------------------------------------ eq. 82: manipulability, 2R arm
def test_eq82_seed_2r_example():
    theta = np.array([0.2, 1.5])
    x_dot = np.array([0.0, 0.1])
    cost = tq.ManipulabilityCost(jacobian_2r, method="finite_difference", delta=1e-5)
    cfg = tq.JointSpaceConfiguration(theta)
    w = ref_manipulability(jacobian_2r(theta))
    assert abs(cost.value(cfg) + w) < TOL
    assert_close(cost.gradient(cfg), -ref_manipulability_gradient(jacobian_2r, theta))
    expected = ref_eq82(jacobian_2r, theta, x_dot, alpha=0.1)
    task = tq.GradientTask([(1.0, cost)], alpha=0.1)
    got = nullspace_solve(jacobian_2r(theta), x_dot, task, theta)
    assert_close(got, expected)
    # The seed's 2R arm with a 2-D task is square: no redundancy, nothing in the null space.
    assert_close(got, np.linalg.solve(jacobian_2r(theta), x_dot))


@pytest.mark.parametrize("n", [3, 5])
def test_eq82_redundant_planar(rng, n):
    """The same law on a redundant planar arm (2-D task, n joints): the null-space term is live."""
    lengths = rng.uniform(0.5, 1.0, n)

    def J_func(theta):
        return jacobian_planar(theta, lengths)

    theta = rng.uniform(-1.0, 1.0, n)
    x_dot = rng.standard_normal(2) * 0.1
    cost = tq.ManipulabilityCost(J_func, method="finite_difference", delta=1e-5)
    expected = ref_eq82(J_func, theta, x_dot, alpha=0.2)
    got = nullspace_solve(J_func(theta), x_dot, tq.GradientTask([(1.0, cost)], alpha=0.2), theta)
    assert_close(got, expected)
    secondary = got - ref_pinv(J_func(theta)) @ x_dot
    assert np.linalg.norm(secondary) > 1e-4
    assert_close(J_func(theta) @ got, x_dot)


def test_eq82_planar_robot_frame_matches_function(rng):
    """The frame-based cost on tq.Robot.planar equals the hand-written chain Jacobian's."""
    n, length = 4, 0.6
    robot = tq.Robot.planar(n_links=n, link_length=length)
    theta = rng.uniform(-1.0, 1.0, n)
    cfg = tq.Configuration(robot, theta)
    frame_cost = tq.ManipulabilityCost("end_effector", rows=[0, 1])
    fn_cost = tq.ManipulabilityCost(lambda q: jacobian_planar(q, np.full(n, length)))
    assert abs(frame_cost.value(cfg) - fn_cost.value(tq.JointSpaceConfiguration(theta))) < TOL
    assert_close(
        frame_cost.forward_difference_gradient(cfg),
        fn_cost.gradient(tq.JointSpaceConfiguration(theta)),
        tol=1e-8,  # two Jacobian computations differ by round-off, divided by delta
    )


# ---------------------------------------- section 7: the seed's hierarchy formula
def ref_section7(J1, x1, J2, x2, z3):
    """θ̇ = J1⁺ẋ1 + (I − J1⁺J1) J2⁺ẋ2 + (I − J1⁺J1)(I − J2⁺J2) z3, as printed."""
    n = J1.shape[1]
    N1 = np.eye(n) - ref_pinv(J1) @ J1
    N2 = np.eye(n) - ref_pinv(J2) @ J2
    return ref_pinv(J1) @ x1 + N1 @ ref_pinv(J2) @ x2 + N1 @ N2 @ z3


@pytest.mark.parametrize("seed", range(3))
def test_section7_formula_is_the_successive_variant(seed):
    rng = np.random.default_rng(seed)
    n = 7
    J1, J2 = rng.standard_normal((3, n)), rng.standard_normal((2, n))
    x1, x2, z3 = rng.standard_normal(3), rng.standard_normal(2), rng.standard_normal(n)
    stack = tq.Stack(
        [[tq.LinearTask(J1, x1)], [tq.LinearTask(J2, x2)], [tq.LinearTask(np.eye(n), z3)]]
    )
    got = tq.solve(stack, np.zeros(n), DT, method="nullspace_successive")
    assert_close(got, ref_section7(J1, x1, J2, x2, z3))
    # ... and it is not the strict recursion when the rows couple (see test_nullspace_laws)
    recursive = tq.solve(stack, np.zeros(n), DT, method="nullspace")
    assert np.linalg.norm(got - recursive) > 1e-3
