"""Cost values and gradients: closed forms, finite differences, Pinocchio's Hessian layout."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from _fd import random_configuration, tangent_central_difference

import taskqp as tq
from taskqp.costs.manipulability import frame_jacobian_derivatives

FRAME = {"panda": "panda_hand", "talos": "gripper_left_joint", "planar": "end_effector"}
REFERENCES = [pin.LOCAL, pin.LOCAL_WORLD_ALIGNED, pin.WORLD]


@pytest.fixture(params=["panda", "talos", "planar"])
def robot(request) -> tq.Robot:
    return request.getfixturevalue(request.param)


def _frame(robot: tq.Robot) -> str:
    return FRAME["planar" if robot.name.startswith("planar") else robot.name]


def check_gradient(cost, robot, q, atol=1e-6):
    cfg = tq.Configuration(robot, q)
    g = cost.gradient(cfg)
    g_fd = tangent_central_difference(robot, q, lambda qq: cost.value(tq.Configuration(robot, qq)))
    assert g.shape == (robot.nv,)
    np.testing.assert_allclose(g, g_fd.reshape(-1), atol=atol)
    return g


# ------------------------------------------------------------ joint limits
def test_joint_limit_gradient(robot, rng):
    g = check_gradient(tq.JointLimitCost(), robot, random_configuration(robot, rng))
    if robot.has_floating_base:
        np.testing.assert_array_equal(g[:6], 0.0)  # the free-flyer has no finite limits


def test_joint_limit_value_closed_form(panda, rng):
    q = random_configuration(panda, rng)
    lo, hi = panda.model.lowerPositionLimit, panda.model.upperPositionLimit
    expected = np.sum(((q - (lo + hi) / 2) / (hi - lo)) ** 2)
    assert abs(tq.JointLimitCost().value(tq.Configuration(panda, q)) - expected) < 1e-14


# ----------------------------------------------------------------- posture
def test_posture_gradient(robot, rng):
    q_ref = random_configuration(robot, rng)
    W = np.diag(rng.uniform(0.1, 2.0, robot.nv))
    check_gradient(tq.PostureCost(q_ref, W), robot, random_configuration(robot, rng))
    check_gradient(tq.PostureCost(), robot, random_configuration(robot, rng))


# ------------------------------------------------- Pinocchio Hessian layout
@pytest.mark.parametrize("reference", REFERENCES)
def test_frame_jacobian_derivatives_match_finite_differences(robot, rng, reference):
    q = random_configuration(robot, rng)
    cfg = tq.Configuration(robot, q)
    fid = cfg.frame_id(_frame(robot))
    dJ = frame_jacobian_derivatives(robot.model, cfg.data, fid, reference, cfg.q)

    def jacobian(qq):
        return tq.Configuration(robot, qq).get_frame_jacobian(_frame(robot), reference)

    dJ_fd = tangent_central_difference(robot, q, jacobian)  # (6, nv, k)
    np.testing.assert_allclose(dJ, dJ_fd.transpose(2, 0, 1), atol=1e-6)


# ---------------------------------------------------------- manipulability
@pytest.mark.parametrize("rows", [None, [0, 1, 2]])
def test_manipulability_analytic_gradient(robot, rng, rows):
    if robot.name.startswith("planar"):
        rows = [0, 1]  # a planar chain only moves its end-effector in x, y
    cost = tq.ManipulabilityCost(_frame(robot), rows=rows)
    assert cost.method == "analytic"
    q = random_configuration(robot, rng)
    g = check_gradient(cost, robot, q)
    assert np.linalg.norm(g) > 1e-3
    cfg = tq.Configuration(robot, q)
    forward = tq.ManipulabilityCost(_frame(robot), rows=rows, method="finite_difference")
    np.testing.assert_allclose(forward.gradient(cfg), g, atol=1e-4)  # O(δ) error


def test_manipulability_value_is_product_of_singular_values(panda, rng):
    cfg = tq.Configuration(panda, random_configuration(panda, rng))
    J = cfg.get_frame_jacobian("panda_hand", pin.LOCAL_WORLD_ALIGNED)
    cost = tq.ManipulabilityCost("panda_hand")
    assert abs(-cost.value(cfg) - np.prod(np.linalg.svd(J, compute_uv=False))) < 1e-14
    lin = tq.ManipulabilityCost("panda_hand", rows=[0, 1, 2])
    assert abs(-lin.value(cfg) - np.prod(np.linalg.svd(J[:3], compute_uv=False))) < 1e-14


def test_manipulability_full_rows_independent_of_reference(panda, rng):
    cfg = tq.Configuration(panda, random_configuration(panda, rng))
    full = [tq.ManipulabilityCost("panda_hand", reference=r).value(cfg) for r in REFERENCES]
    np.testing.assert_allclose(full, full[0], rtol=1e-12)
    linear = [
        tq.ManipulabilityCost("panda_hand", rows=[0, 1, 2], reference=r).value(cfg)
        for r in (pin.LOCAL_WORLD_ALIGNED, pin.WORLD)
    ]
    assert abs(linear[0] - linear[1]) > 1e-4  # a row subset does depend on it


def jacobian_2r(theta, L1=1.0, L2=0.7):
    t1, t2 = theta
    s1, s12 = np.sin(t1), np.sin(t1 + t2)
    c1, c12 = np.cos(t1), np.cos(t1 + t2)
    return np.array([[-L1 * s1 - L2 * s12, -L2 * s12], [L1 * c1 + L2 * c12, L2 * c12]])


def jacobian_2r_derivative(theta, L1=1.0, L2=0.7):
    """``dJ[k] = ∂J/∂θ_k`` of the 2R Jacobian, by hand."""
    t1, t2 = theta
    s1, s12 = np.sin(t1), np.sin(t1 + t2)
    c1, c12 = np.cos(t1), np.cos(t1 + t2)
    d1 = np.array([[-L1 * c1 - L2 * c12, -L2 * c12], [-L1 * s1 - L2 * s12, -L2 * s12]])
    d2 = np.array([[-L2 * c12, -L2 * c12], [-L2 * s12, -L2 * s12]])
    return np.stack([d1, d2])


@pytest.mark.parametrize("theta2", [1.5, -0.8, 2.9, 1e-3, -1e-5])
def test_manipulability_2r_closed_form(theta2):
    """2R arm: w = L1 L2 |sin θ2|, ∇w = (0, L1 L2 cos θ2 sign(sin θ2))."""
    L1, L2 = 1.0, 0.7
    theta = np.array([0.4, theta2])
    cfg = tq.JointSpaceConfiguration(theta)
    cost = tq.ManipulabilityCost(jacobian_2r, jacobian_derivative=jacobian_2r_derivative)
    assert cost.method == "analytic"
    # the value is the seed's √det(J Jᵀ): near w = 0 the determinant's round-off
    # (~1e-16) becomes ~1e-16 / (2w) on w, hence the looser bound
    assert abs(-cost.value(cfg) - L1 * L2 * abs(np.sin(theta2))) < 1e-10
    grad_w = np.array([0.0, L1 * L2 * np.cos(theta2) * np.sign(np.sin(theta2))])
    np.testing.assert_allclose(-cost.gradient(cfg), grad_w, atol=1e-12)


def test_manipulability_gradient_finite_at_singularity(planar):
    """At w = 0 (stretched arm, θ2 = 0) the analytic gradient is finite and bounded."""
    L1, L2 = 1.0, 0.7
    cost = tq.ManipulabilityCost(jacobian_2r, jacobian_derivative=jacobian_2r_derivative)
    g = cost.gradient(tq.JointSpaceConfiguration(np.array([0.4, 0.0])))
    assert np.all(np.isfinite(g))
    # one-sided derivative of L1 L2 |sin θ2| at 0: magnitude L1 L2 along θ2
    np.testing.assert_allclose(np.abs(g), [0.0, L1 * L2], atol=1e-12)
    for theta2 in np.geomspace(1e-2, 1e-12, 6):
        g = cost.gradient(tq.JointSpaceConfiguration(np.array([0.4, theta2])))
        assert np.linalg.norm(g) <= L1 * L2 * (1 + 1e-9)
    frame = tq.ManipulabilityCost("end_effector", rows=[0, 1])
    cfg = tq.Configuration(planar, np.zeros(planar.nq))  # fully stretched: rank 1
    assert abs(frame.value(cfg)) < 1e-12
    g = frame.gradient(cfg)
    assert np.all(np.isfinite(g)) and np.linalg.norm(g) < 10.0


def test_manipulability_more_rows_than_joints_is_zero():
    robot = tq.Robot.planar(n_links=2)
    cost = tq.ManipulabilityCost("end_effector")  # 6 rows, 2 joints: det(J Jᵀ) = 0
    cfg = tq.Configuration(robot, np.array([0.3, 0.5]))
    assert abs(cost.value(cfg)) < 1e-12
    np.testing.assert_array_equal(cost.gradient(cfg), np.zeros(2))


def test_manipulability_descent_increases_w(panda, rng):
    cfg = tq.Configuration(panda, random_configuration(panda, rng))
    cost = tq.ManipulabilityCost("panda_hand")
    v = tq.solve(tq.Stack([[tq.GradientTask([(1.0, cost)], alpha=1.0)]]), cfg, 0.01, "nullspace")
    w0 = -cost.value(cfg)
    w1 = -cost.value(tq.Configuration(panda, cfg.integrate(v, 1e-3)))
    assert w1 > w0


def test_manipulability_on_floating_base_frame_needs_no_special_case(talos, rng):
    q = random_configuration(talos, rng)
    cost = tq.ManipulabilityCost("left_sole_link", rows=[0, 1, 2])
    check_gradient(cost, talos, q)


def test_manipulability_gradient_matches_textbook_formula(panda, rng):
    """Away from singularities: ∂w/∂q_k = w · tr((J Jᵀ)⁻¹ J (∂J/∂q_k)ᵀ)."""
    cfg = tq.Configuration(panda, random_configuration(panda, rng))
    fid = cfg.frame_id("panda_hand")
    J = cfg.get_frame_jacobian("panda_hand", pin.LOCAL_WORLD_ALIGNED)
    dJ = frame_jacobian_derivatives(panda.model, cfg.data, fid, pin.LOCAL_WORLD_ALIGNED, cfg.q)
    w = np.sqrt(np.linalg.det(J @ J.T))
    inv = np.linalg.inv(J @ J.T)
    textbook = np.array([w * np.trace(inv @ J @ dJ[k].T) for k in range(panda.nv)])
    got = -tq.ManipulabilityCost("panda_hand").gradient(cfg)
    np.testing.assert_allclose(got, textbook, atol=1e-12)
