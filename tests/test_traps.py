"""What a user who calls the API the obvious way gets, where it used to be a silent trap.

The error cases (flat lists, repeated tasks, gains, Pink's argument order,
settings...) are in the bad-input catalogue, ``test_bad_input.py``; here are
the cases that now have a meaning: the explicit stack constructors, the start
outside the joint limits being reported, the read-only ``cfg.q``, the one-line
``SolveResult``, and plain joint vectors wherever no robot is needed.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import taskqp as tq
from taskqp import exceptions as ex
from taskqp.limits import OutsideLimitsWarning

DT = 0.01


def _hand(cfg: tq.Configuration, shift=(0.05, 0.0, 0.0)) -> tq.FrameTask:
    hand = tq.FrameTask("panda_hand", position_cost=1.0, orientation_cost=0.0, name="hand")
    hand.set_target_from_configuration(cfg)
    pose = hand.target.copy()
    pose.translation = pose.translation + np.asarray(shift)
    hand.set_target(pose)
    return hand


# ------------------------------------------------------------------ stacks
def test_explicit_constructors_mean_what_their_names_say(panda):
    cfg = tq.Configuration(panda)
    hand, posture = _hand(cfg), tq.PostureTask(cost=0.1, name="posture")
    one = tq.Stack.single([hand, posture])
    each = tq.Stack.one_per_level([hand, posture])
    assert [lv.tasks for lv in one] == [(hand, posture)]
    assert [lv.tasks for lv in each] == [(hand,), (posture,)]
    # Same velocities as the nested spellings the flat-list error shows.
    for built, nested in ((one, [[hand, posture]]), (each, [[hand], [posture]])):
        np.testing.assert_array_equal(
            tq.solve(built, cfg, DT, solver="daqp"), tq.solve(nested, cfg, DT, solver="daqp")
        )
    # One weighted level and strict priorities really differ here: the hand gets
    # its full step only when it has a level of its own.
    v_one = tq.solve(one, cfg, DT, solver="daqp")
    v_each = tq.solve(each, cfg, DT, solver="daqp")
    assert np.linalg.norm(v_one - v_each) > 1e-3


def test_unambiguous_spellings_still_work(panda):
    cfg = tq.Configuration(panda)
    hand, posture, damping = _hand(cfg), tq.PostureTask(cost=0.1), tq.DampingTask(cost=0.01)
    assert len(tq.Stack(hand)) == 1
    assert len(tq.Stack([hand])) == 1
    mixed = tq.Stack([[hand], posture, [damping]])  # a bare task as a level among lists
    assert [len(lv.tasks) for lv in mixed] == [1, 1, 1]
    v = tq.solve(mixed, cfg, DT, solver="daqp")
    np.testing.assert_array_equal(
        v, tq.solve([[hand], [posture], [damping]], cfg, DT, "lexicographic", "daqp")
    )


def test_two_equal_but_distinct_tasks_are_allowed():
    # Two objects with the same rows are two objectives (the check is on identity).
    a = tq.LinearTask(np.eye(2), np.ones(2), name="pull")
    b = tq.LinearTask(np.eye(2), np.ones(2), name="pull")
    v = tq.solve([[a], [b]], np.zeros(2), DT)
    np.testing.assert_allclose(v, np.ones(2), atol=1e-12)


# ------------------------------------------------------------------- gains
@pytest.mark.parametrize("gain", [0.0, 0.3, 1.0])
def test_gains_in_the_documented_range_are_kept(gain):
    task = tq.PostureTask(gain=gain)
    assert task.gain == gain
    task.set_gain(1.0 - gain)
    assert task.gain == 1.0 - gain


# ------------------------------------------------------------ the start
def _outside_start(panda: tq.Robot) -> tq.Configuration:
    q = panda.q0.copy()
    q[3] = 0.2  # panda_joint4's range is [-3.07, -0.07] rad
    return tq.Configuration(panda, q)


def test_start_outside_the_limits_is_reported_and_warned_once(panda):
    cfg = _outside_start(panda)
    limits = [tq.ConfigurationLimit(gain=0.5), tq.VelocityLimit()]
    solver = tq.Solver([[tq.PostureTask(cost=0.1)]], limits=limits, solver="daqp")
    with pytest.warns(OutsideLimitsWarning, match="panda_joint4") as caught:
        solver.solve(cfg, DT)
    assert len(caught) == 1
    assert len(solver.last_result.outside_limits) == 1
    assert solver.last_result.outside_limits[0].startswith("panda_joint4: q = 0.2 outside [")
    assert "outside their limits" in repr(solver.last_result)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no second warning from the same solver
        for _ in range(400):
            cfg.integrate_inplace(solver.solve(cfg, DT), DT)
            if not solver.last_result.outside_limits:
                break
    # Recovery worked, and the report followed the configuration back inside.
    q_min, q_max = panda.model.lowerPositionLimit[3], panda.model.upperPositionLimit[3]
    assert q_min <= cfg.q[3] <= q_max + 1e-9
    assert solver.last_result.outside_limits == []
    # After reset() (a new episode) the next start is checked again, without a new warning.
    solver.reset()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        solver.solve(_outside_start(panda), DT)
    assert [e.split(":")[0] for e in solver.last_result.outside_limits] == ["panda_joint4"]


def test_start_inside_the_limits_reports_nothing(panda):
    solver = tq.Solver([[tq.PostureTask(cost=0.1)]], limits=[tq.ConfigurationLimit()])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        solver.solve(tq.Configuration(panda), DT)
    assert solver.last_result.outside_limits == []


def test_the_compiled_path_reports_the_start_too(panda):
    if not tq.kernel.available():
        pytest.skip("the compiled kernel is not built")
    solver = tq.Solver([[tq.PostureTask(cost=0.1)]], limits=[tq.ConfigurationLimit()])
    with pytest.warns(OutsideLimitsWarning):
        solver.solve(_outside_start(panda), DT)
    assert solver.last_result.backend == "kernel"
    assert [e.split(":")[0] for e in solver.last_result.outside_limits] == ["panda_joint4"]


# ------------------------------------------------------------ cfg.q
def test_configuration_q_is_read_only(panda):
    cfg = tq.Configuration(panda)
    q = cfg.q
    with pytest.raises(ValueError, match="read-only"):
        q[0] = 1.0
    np.testing.assert_array_equal(cfg.q, panda.q0)
    edited = cfg.q.copy()  # the documented way to a vector one may edit
    edited[0] = 0.3
    cfg.update(edited)
    assert cfg.q[0] == 0.3
    plain = tq.JointSpaceConfiguration(np.zeros(3))
    with pytest.raises(ValueError, match="read-only"):
        plain.q[1] = 2.0


# ------------------------------------------------------------ SolveResult
def test_solve_result_repr_is_one_short_line_and_summary_is_the_table(panda):
    cfg = tq.Configuration(panda)
    solver = tq.Solver(
        [[_hand(cfg)], [tq.PostureTask(cost=0.1)]],
        solver="daqp",
        limits=[tq.ConfigurationLimit(), tq.VelocityLimit()],
    )
    v = solver.solve(cfg, DT)
    result = solver.last_result
    line = repr(result)
    assert "\n" not in line and len(line) < 160, line
    assert "Model" not in line and "array" not in line
    assert line.startswith("SolveResult(lexicographic on daqp: 2 level(s)")
    assert f"{np.linalg.norm(v):.4g}" in line
    table = result.summary().splitlines()
    assert table[0] == line[len("SolveResult(") : -1]
    rows = [r for r in table if "level " in r and "(" in r]
    assert len(rows) == 2
    for row, report in zip(rows, result.levels, strict=True):
        assert row.strip().startswith(report.label)
        assert f"{report.residual:.3g}" in row
    assert table[-1].startswith("  active: ")


# ------------------------------------------------------ plain joint vectors
L1, L2 = 1.0, 0.8


def _jacobian_2r(theta):
    t1, t2 = theta
    return np.array(
        [
            [-L1 * np.sin(t1) - L2 * np.sin(t1 + t2), -L2 * np.sin(t1 + t2)],
            [L1 * np.cos(t1) + L2 * np.cos(t1 + t2), L2 * np.cos(t1 + t2)],
        ]
    )


@pytest.mark.parametrize("theta", [[0.3, 0.9], [-1.2, 2.0], [0.5, -0.4]])
def test_manipulability_of_the_2r_arm_takes_a_plain_q(theta):
    theta = np.asarray(theta)
    cost = tq.ManipulabilityCost(_jacobian_2r)
    # Closed form: det J = l1 l2 sin θ2, so H = −l1 l2 |sin θ2|, ∂H/∂θ = (0, −l1 l2 cos θ2 sgn).
    s2, c2 = np.sin(theta[1]), np.cos(theta[1])
    assert cost.value(theta) == pytest.approx(-L1 * L2 * abs(s2), abs=1e-12)
    assert cost.value(list(theta)) == cost.value(theta)
    expected = np.array([0.0, -L1 * L2 * c2 * np.sign(s2)])
    np.testing.assert_allclose(cost.gradient(theta), expected, atol=1e-5)
    np.testing.assert_allclose(cost.manipulability(theta), L1 * L2 * abs(s2), atol=1e-12)


def test_every_built_in_cost_takes_a_plain_q():
    q = np.array([0.2, -0.5, 0.9])
    costs = [
        tq.PostureCost(q_ref=np.zeros(3)),
        tq.JointLimitCost(q_min=-np.ones(3), q_max=np.ones(3)),
        tq.ManipulabilityCost(lambda th: np.diag(np.cos(th))),
    ]
    as_cfg = tq.JointSpaceConfiguration(q)
    for cost in costs:
        assert cost.value(q) == cost.value(as_cfg)
        np.testing.assert_array_equal(cost.gradient(q), cost.gradient(as_cfg))
        # the gradient agrees with central differences of the value (an independent route)
        np.testing.assert_allclose(
            cost.gradient(q), cost.finite_difference_gradient(q), rtol=1e-5, atol=1e-7
        )


def test_a_users_own_cost_takes_a_plain_q():
    class Quadratic(tq.Cost):
        def value(self, configuration):
            return 0.5 * float(configuration.q @ configuration.q)

        def gradient(self, configuration):
            return configuration.q.copy()

    q = np.array([1.0, -2.0])
    assert Quadratic().value(q) == 2.5
    np.testing.assert_array_equal(Quadratic().gradient(q), q)


def test_a_cost_that_needs_a_robot_says_so_for_a_plain_q():
    with pytest.raises(ex.UnsupportedError, match="needs a robot model"):
        tq.ManipulabilityCost("panda_hand").value(np.zeros(7))


def test_tasks_compute_rows_take_a_plain_q():
    rng = np.random.default_rng(4)
    A, b = rng.standard_normal((2, 3)), rng.standard_normal(2)
    q = rng.standard_normal(3)
    rows = tq.LinearTask(A, b).compute_rows(q, DT)
    np.testing.assert_array_equal(rows.A, A)
    np.testing.assert_array_equal(rows.b, b)
    posture = tq.PostureTask(target=np.zeros(3), gain=0.5).compute_rows(q, DT)
    np.testing.assert_allclose(posture.b, -0.5 / DT * q)  # b = −(gain/dt)(q − target)
    bounds = tq.LinearInequalityTask(A, -1.0, 1.0).compute_bounds(q, DT)
    np.testing.assert_array_equal(bounds.A, A)
    grad = tq.GradientTask(tq.PostureCost(q_ref=np.zeros(3)), alpha=0.2).compute_rows(q, DT)
    np.testing.assert_allclose(grad.b, -0.2 * q)


def test_testing_helpers_take_a_plain_q():
    rng = np.random.default_rng(5)
    A, b = rng.standard_normal((4, 3)), rng.standard_normal(4)
    v = tq.testing.weighted_least_squares([[tq.LinearTask(A, b)]], np.zeros(3), DT, damping=0.0)
    np.testing.assert_allclose(v, np.linalg.lstsq(A, b, rcond=None)[0], atol=1e-10)
    tq.testing.assert_closed_form_agrees([[tq.LinearTask(A, b)]], np.zeros(3), DT)
