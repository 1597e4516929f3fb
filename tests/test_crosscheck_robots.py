"""Closed form vs QP formulations on real robots, through the public helper taskqp.testing."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from _backends import EXACT, FIRST_ORDER

import taskqp as tq
from taskqp.testing import assert_closed_form_agrees, compare

SOLVERS = [*EXACT, *FIRST_ORDER]


def _moved(cfg, frame, dp, rot=0.0):
    T = cfg.get_transform_frame_to_world(frame)
    return pin.SE3(T.rotation @ pin.utils.rpyToMatrix(rot, 0.0, 0.0), T.translation + dp)


def test_panda_hierarchy_equals_recursion(panda):
    cfg = tq.Configuration(panda)
    hand = tq.FrameTask("panda_hand_tcp", position_cost=1.0, orientation_cost=0.5)
    hand.set_target(_moved(cfg, "panda_hand_tcp", np.array([0.01, -0.01, 0.02]), 0.05))
    stack = tq.Stack([[hand], [tq.PostureTask(cost=0.1)]])
    assert_closed_form_agrees(stack, cfg, 0.01, methods=["lexicographic"], solvers=SOLVERS)


def test_panda_weighted_equals_least_squares(panda):
    cfg = tq.Configuration(panda)
    hand = tq.FrameTask("panda_hand_tcp")
    hand.set_target(_moved(cfg, "panda_hand_tcp", np.array([0.02, 0.0, -0.01])))
    stack = tq.Stack([[hand, tq.PostureTask(cost=0.1)]])
    assert_closed_form_agrees(
        stack, cfg, 0.01, methods=["weighted"], solvers=["daqp", "quadprog"], damping=1e-6
    )


def test_talos_whole_body_with_contact_constraints(talos):
    cfg = tq.Configuration(talos)
    soles = []
    for name in ("left_sole_link", "right_sole_link"):
        t = tq.FrameTask(name, name=name)
        t.set_target_from_configuration(cfg)
        soles.append(t)
    com = tq.ComTask(cost=1.0)
    com.set_target(cfg.get_com_in_world() + np.array([0.01, 0.005, -0.005]))
    hand = tq.FrameTask("gripper_left_base_link", position_cost=1.0, orientation_cost=0.2)
    hand.set_target(_moved(cfg, "gripper_left_base_link", np.array([0.02, 0.01, 0.02])))
    stack = tq.Stack([[com], [hand], [tq.PostureTask(cost=0.1)]])
    report = assert_closed_form_agrees(
        stack,
        cfg,
        0.005,
        constraints=soles,
        methods=["lexicographic"],
        solvers=["daqp", "quadprog"],
    )
    assert len(report.runs) == 2
    v = report.runs[0].v
    for sole in soles:  # the contacts hold exactly
        rows = sole.compute_rows(cfg, 0.005)
        np.testing.assert_allclose(rows.A @ v, rows.b, atol=1e-9)


def test_planar_seed_setting_equals_recursion(planar):
    cfg = tq.Configuration(planar, np.array([0.3, -0.4, 0.5, 0.2, -0.1]))
    ee = tq.FrameTask("end_effector", position_cost=[1.0, 1.0, 0.0], orientation_cost=0.0)
    ee.set_target(_moved(cfg, "end_effector", np.array([0.03, -0.02, 0.0])))
    grad = tq.GradientTask([(1.0, tq.JointLimitCost()), (0.3, tq.PostureCost())], alpha=0.2)
    assert_closed_form_agrees(
        tq.Stack([[ee], [grad]]), cfg, 0.01, methods=["lexicographic"], solvers=SOLVERS
    )


def test_compare_reports_active_limits(planar):
    cfg = tq.Configuration(planar, np.array([0.3, -0.4, 0.5, 0.2, -0.1]))
    ee = tq.FrameTask("end_effector", position_cost=[1.0, 1.0, 0.0], orientation_cost=0.0)
    ee.set_target(_moved(cfg, "end_effector", np.array([0.5, -0.4, 0.0])))
    stack = tq.Stack([[ee], [tq.PostureTask(cost=0.1)]])
    limits = [tq.VelocityLimit()]
    report = compare(stack, cfg, 0.01, limits=limits, methods=["lexicographic"], solvers=["daqp"])
    run = report.runs[0]
    assert run.active, "a 0.6 m jump in 10 ms must saturate the 2 rad/s velocity limits"
    assert all(name.startswith("joint") and "(velocity)" in name for name in run.active)
    assert "active" in str(report)
    assert np.all(np.abs(run.v) <= 2.0 + 1e-9)
    with pytest.raises(AssertionError, match="active"):
        assert_closed_form_agrees(
            stack, cfg, 0.01, limits=limits, methods=["lexicographic"], solvers=["daqp"]
        )


@pytest.mark.parametrize("solver", ["daqp", "quadprog", "proxqp"])
def test_panda_reach_through_degenerate_vertices(panda, solver):
    """A far reach saturates several joints at once; the level QPs then sit on degenerate
    vertices (nearly parallel active bounds). Regression: DAQP called one infeasible."""
    cfg = tq.Configuration(panda)
    hand = tq.FrameTask("panda_hand", position_cost=1.0, orientation_cost=0.0, gain=0.3)
    target = cfg.get_transform_frame_to_world("panda_hand")
    target.translation = np.array([0.9, 0.0, 0.5])
    hand.set_target(target)
    stack = tq.Stack([[hand], [tq.PostureTask(cost=0.1, gain=0.1)]])
    limits = [tq.ConfigurationLimit(), tq.VelocityLimit()]
    solver_obj = tq.Solver(stack, solver=solver, limits=limits)
    model = panda.model
    tol = 1e-9 if solver != "proxqp" else 1e-6
    for _ in range(160):
        v = solver_obj.solve(cfg, 0.01)
        assert np.all(np.abs(v) <= model.velocityLimit + tol)
        cfg.integrate_inplace(v, 0.01)
        assert np.all(cfg.q <= model.upperPositionLimit + 1e-6)
        assert np.all(cfg.q >= model.lowerPositionLimit - 1e-6)


def test_backends_agree_with_inequality_level_and_limits():
    rng = np.random.default_rng(3)
    nv = 7
    box = tq.LinearInequalityTask(rng.standard_normal((2, nv)), -0.05, 0.05, name="box")
    track = tq.LinearTask(rng.standard_normal((3, nv)), 2 * rng.standard_normal(3))
    stack = tq.Stack([[box], [track], [tq.DampingTask(0.1)]])
    limits = [tq.VelocityLimit(v_max=np.full(nv, 0.3))]
    with pytest.raises(tq.exceptions.UnsupportedError, match="reference='quadprog'"):
        compare(stack, np.zeros(nv), 0.01, limits=limits, methods=["lexicographic"])
    report = tq.testing.assert_backends_agree(
        stack,
        np.zeros(nv),
        0.01,
        limits=limits,
        methods=["lexicographic"],
        solvers=["daqp", "proxqp"],
        atol=1e-5,
    )
    assert any(r.active for r in report.runs)
