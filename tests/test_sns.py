"""Saturation in the Null Space (method="sns") against independent references.

* Where no limit binds it is the closed-form recursion, to 1e-10.
* One task with task scaling (the optimal SNS): it is the answer of an
  independent LP + QP pair, "maximise the scale, then the smallest velocity,
  within the box" (scipy's HiGHS, then quadprog through qpsolvers).
* Several levels: the limits hold, and SNS's residuals are never better than
  the lexicographic QP's at the first level where they differ; where and by
  how much they differ is printed by ``test_multi_task_difference_distribution``
  (``pytest tests/test_sns.py -s``): the figures docs/theory.rst quotes.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import qpsolvers
from hypothesis import given
from hypothesis import strategies as st
from scipy.optimize import linprog

import taskqp as tq
from taskqp.exceptions import InfeasibleError, UnsupportedError
from taskqp.formulations.nullspace import solve_nullspace
from taskqp.testing import assert_sns_consistent, sns_check

DT = 0.01


def _mid(robot: tq.Robot) -> np.ndarray:
    """A configuration half-way between every joint's position limits (a floating base at rest)."""
    model = robot.model
    q = pin.neutral(model)
    lo, hi = model.lowerPositionLimit, model.upperPositionLimit
    finite = (np.abs(lo) < 50.0) & (np.abs(hi) < 50.0)  # a free-flyer's are ±huge
    q[finite] = 0.5 * (lo[finite] + hi[finite])
    return q


def _moved(cfg: tq.Configuration, frame: str, dp: np.ndarray) -> pin.SE3:
    T = cfg.get_transform_frame_to_world(frame)
    return pin.SE3(T.rotation, T.translation + dp)


def _posture(cfg: tq.Configuration, offset: float = 1e-3) -> tq.PostureTask:
    """A posture task a little away from ``cfg`` (rad): its level asks little."""
    posture = tq.PostureTask(cost=0.1)
    target = cfg.q.copy()
    start = 7 if cfg.q.size != cfg.nv else 0  # a floating base's pose stays as it is
    target[start:] += offset * np.cos(np.arange(target.size - start))
    posture.set_target(target)
    return posture


def _limits() -> list:
    return [tq.ConfigurationLimit(), tq.VelocityLimit()]


def _assert_is_closed_form(stack, cfg, limits, constraints=()) -> None:
    # The closed form is a velocity-level law: compare before the position-level correction.
    solver = tq.Solver(
        stack,
        method="sns",
        limits=limits,
        constraints=list(constraints),
        project_constraints=False,
    )
    v = solver.solve(cfg, DT)
    res = solver.last_result
    assert all(r.scale == 1.0 and not r.saturated for r in res.levels), res.levels
    # The box was there, and it did not bind: the test compares under limits.
    assert np.isfinite(solver.layout.ub).any() and not res.active
    levels = ([list(constraints)] if constraints else []) + [list(lv.tasks) for lv in stack]
    v_closed = solve_nullspace(tq.Stack(levels), cfg, DT)
    np.testing.assert_allclose(v, v_closed, rtol=0.0, atol=1e-10)


# ---------------------------------------------------------------- no limit binds
def test_planar_nothing_binds_is_the_closed_form():
    robot = tq.Robot.planar(n_links=5, link_length=0.4)
    cfg = tq.Configuration(robot, np.array([0.3, -0.4, 0.5, 0.2, -0.1]))
    ee = tq.FrameTask("end_effector", position_cost=[1.0, 1.0, 0.0], orientation_cost=0.0)
    ee.set_target(_moved(cfg, "end_effector", np.array([1e-3, -5e-4, 0.0])))
    link = tq.FrameTask("link3", position_cost=[0.0, 1.0, 0.0], orientation_cost=0.0)
    link.set_target(_moved(cfg, "link3", np.array([0.0, 2e-4, 0.0])))
    stack = tq.Stack([[ee], [link], [_posture(cfg)]])
    _assert_is_closed_form(stack, cfg, _limits())


def test_panda_nothing_binds_is_the_closed_form(panda):
    cfg = tq.Configuration(panda, _mid(panda))
    hand = tq.FrameTask("panda_hand_tcp", position_cost=1.0, orientation_cost=0.5)
    hand.set_target(_moved(cfg, "panda_hand_tcp", np.array([1e-3, -1e-3, 2e-3])))
    _assert_is_closed_form(tq.Stack([[hand], [_posture(cfg)]]), cfg, _limits())


@pytest.mark.parametrize("floating", [True, False], ids=["floating base", "fixed base"])
def test_talos_nothing_binds_is_the_closed_form(floating):
    robot = tq.Robot.from_example("talos", floating_base=floating)
    cfg = tq.Configuration(robot, _mid(robot))
    soles = []
    for name in ("left_sole_link", "right_sole_link"):
        sole = tq.FrameTask(name, name=name)
        sole.set_target_from_configuration(cfg)
        soles.append(sole)
    hand = tq.FrameTask("gripper_left_base_link", position_cost=1.0, orientation_cost=0.2)
    hand.set_target(_moved(cfg, "gripper_left_base_link", np.array([1e-3, 5e-4, 1e-3])))
    com = tq.ComTask(cost=1.0)
    com.set_target(cfg.get_com_in_world() + np.array([5e-4, 2e-4, 0.0]))
    levels = [[com], [hand], [_posture(cfg)]] if floating else [[hand], [_posture(cfg)]]
    constraints = soles if floating else []
    _assert_is_closed_form(tq.Stack(levels), cfg, _limits(), constraints)


# ------------------------------------------------ one task: the optimal SNS is the QP's
def _scale_then_min_norm(A, b, lb, ub):
    """Independent reference: ``max s`` s.t. ``A v = s b``, box; then ``min ‖v‖`` at that s."""
    n = A.shape[1]
    c = np.zeros(n + 1)
    c[-1] = -1.0
    lp = linprog(
        c,
        A_eq=np.hstack([A, -b[:, None]]),
        b_eq=np.zeros(A.shape[0]),
        bounds=[*zip(lb, ub, strict=True), (0.0, 1.0)],
        method="highs",
    )
    assert lp.status == 0, lp.message
    s = float(lp.x[-1])
    # A hair inside the face the LP found, so that the QP is strictly feasible.
    s_in = s * (1.0 - 1e-10)
    v = qpsolvers.solve_qp(np.eye(n), np.zeros(n), A=A, b=s_in * b, lb=lb, ub=ub, solver="quadprog")
    assert v is not None
    return s, v


def _single_task_case(seed: int):
    """A planar chain (3-7 links, joints within ±1 rad), a tip step of up to 2 cm (and 1°)."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 8))
    robot = tq.Robot.planar(
        n_links=n, link_length=0.3, q_min=-1.0, q_max=1.0, v_max=rng.uniform(0.2, 1.5, n)
    )
    cfg = tq.Configuration(robot, rng.uniform(-1.0, 1.0, n))
    turn = rng.random() < 0.5
    ee = tq.FrameTask(
        "end_effector",
        position_cost=[1.0, 1.0, 0.0],
        orientation_cost=[0.0, 0.0, 0.3] if turn else 0.0,
    )
    T = cfg.get_transform_frame_to_world("end_effector")
    R = pin.utils.rpyToMatrix(0.0, 0.0, rng.uniform(-0.02, 0.02))
    ee.set_target(pin.SE3(T.rotation @ R, T.translation + rng.uniform(-0.02, 0.02, 3) * [1, 1, 0]))
    return cfg, tq.Stack([[ee]])


def _sns_and_reference(seed: int, eps: float = 1e-4, optimal: bool = True):
    cfg, stack = _single_task_case(seed)
    solver = tq.Solver(stack, method="sns", limits=_limits(), eps=eps, optimal=optimal)
    v = solver.solve(cfg, DT)
    A, b = solver.layout.level(0).weighted
    box = tq.velocity_box(_limits(), cfg, DT)
    s_ref, v_ref = _scale_then_min_norm(A, b, box.lower, box.upper)
    return v, solver.last_result.levels[0], s_ref, v_ref


SINGLE_TASK_SEEDS = range(300)


def test_single_task_optimal_sns_is_max_scale_then_min_norm():
    worst_scale = worst_v = 0.0
    for seed in SINGLE_TASK_SEEDS:
        v, level, s_ref, v_ref = _sns_and_reference(seed)
        worst_scale = max(worst_scale, abs(level.scale - s_ref))
        worst_v = max(worst_v, float(np.abs(v - v_ref).max()))
        assert level.scale == pytest.approx(s_ref, abs=1e-8), seed
        np.testing.assert_allclose(v, v_ref, rtol=0.0, atol=1e-6, err_msg=f"seed {seed}")
    print(
        f"\noptimal SNS vs LP + QP, {len(SINGLE_TASK_SEEDS)} cases: "
        f"max |ds| = {worst_scale:.1e}, max |dv| = {worst_v:.1e} rad/s"
    )


@pytest.mark.parametrize("seed", [488, 1219, 1449])
def test_where_a_saturation_set_is_nearly_singular_the_truncation_decides(seed):
    """Three cases in the first 1500 seeds differ at eps = 1e-4 (by |ds| < 1e-4).

    Their saturation set leaves the level a singular value under 1e-4, which the
    truncated SVD does not invert (as the closed form would not); with eps = 1e-6
    they are the LP + QP answer too.
    """
    _, coarse, s_ref, _ = _sns_and_reference(seed)
    assert 0.0 < s_ref - coarse.scale < 1e-4
    v, fine, s_ref, v_ref = _sns_and_reference(seed, eps=1e-6)
    assert fine.scale == pytest.approx(s_ref, abs=1e-8)
    np.testing.assert_allclose(v, v_ref, rtol=0.0, atol=1e-6)


def test_the_single_task_cases_cover_saturation_scaling_and_release():
    """The cases above are not vacuous: some saturate and finish, some must scale,
    and in some the basic SNS (saturations only) stops short of the optimum."""
    finished = scaled = short = 0
    for seed in SINGLE_TASK_SEEDS:
        v, level, _, _ = _sns_and_reference(seed)
        v_basic, basic, _, _ = _sns_and_reference(seed, optimal=False)
        finished += level.scale == 1.0 and bool(level.saturated)
        scaled += level.scale < 1.0
        short += basic.scale < level.scale - 1e-9 or float(np.abs(v - v_basic).max()) > 1e-9
        assert basic.scale <= level.scale + 1e-12  # the basic SNS never scales further
    print(
        f"\n{len(SINGLE_TASK_SEEDS)} single-task cases: {finished} saturate and finish, "
        f"{scaled} scale, the basic SNS stops short in {short}"
    )
    assert finished >= 20 and scaled >= 20 and short >= 3, (finished, scaled, short)


# ------------------------------------------------------------------- several levels
def _multi_task_case(seed: int):
    rng = np.random.default_rng(1000 + seed)
    n = 7
    robot = tq.Robot.planar(n_links=n, link_length=0.25, v_max=rng.uniform(0.3, 1.2, n))
    cfg = tq.Configuration(robot, rng.uniform(-1.2, 1.2, n))
    ee = tq.FrameTask("end_effector", position_cost=[1.0, 1.0, 0.0], orientation_cost=0.0)
    ee.set_target(_moved(cfg, "end_effector", rng.uniform(-0.01, 0.01, 3) * [1.0, 1.0, 0.0]))
    mid = tq.FrameTask("link4", position_cost=[0.0, 1.0, 0.0], orientation_cost=0.0)
    mid.set_target(_moved(cfg, "link4", rng.uniform(-0.005, 0.005, 3) * [1.0, 1.0, 0.0]))
    posture = tq.PostureTask(cost=0.1)
    posture.set_target(cfg.q + rng.uniform(-0.02, 0.02, n))
    return cfg, tq.Stack([[ee], [mid], [posture]])


@pytest.mark.parametrize("seed", range(30))
def test_multi_task_limits_hold_and_sns_is_never_better_than_the_qp(seed):
    cfg, stack = _multi_task_case(seed)
    report = assert_sns_consistent(stack, cfg, DT, limits=_limits(), solver="quadprog")
    assert report.limit_violation == 0.0  # the box holds exactly, not to a tolerance


def test_multi_task_difference_distribution():
    """Where and by how much SNS differs from the QP on the 30 cases above (recomputed here)."""
    diffs, levels = [], []
    for seed in range(30):
        cfg, stack = _multi_task_case(seed)
        report = sns_check(stack, cfg, DT, limits=_limits(), solver="quadprog")
        if report.first_difference is not None:
            levels.append(report.first_difference[0])
            diffs.append(report.first_difference[1])
    # Both kinds occur: cases where SNS is the QP's answer, and cases where it is worse.
    assert 0 < len(diffs) < 30, len(diffs)
    assert min(diffs) > 0.0
    where = {k + 1: levels.count(k) for k in sorted(set(levels))}
    print(
        f"\nSNS vs lexicographic QP, 30 seeded 7-link cases: {30 - len(diffs)} the same, "
        f"{len(diffs)} first worse at level (count) {where}; residual gap "
        f"median {np.median(diffs):.3g}, max {max(diffs):.3g} (cost-weighted rows, m/s)"
    )


# ------------------------------------------------------- planar chains at their limits
@given(
    seed=st.integers(0, 2**31 - 1),
    n=st.integers(3, 7),
    at_limit=st.lists(st.booleans(), min_size=7, max_size=7),
)
def test_property_planar_chain_at_its_limits(seed, n, at_limit):
    rng = np.random.default_rng(seed)
    q_max = 1.2
    robot = tq.Robot.planar(n_links=n, link_length=0.3, q_min=-q_max, q_max=q_max, v_max=0.8)
    q = rng.uniform(-q_max, q_max, n)
    for i in range(n):  # some joints exactly on a position limit
        if at_limit[i]:
            q[i] = q_max if rng.random() < 0.5 else -q_max
    cfg = tq.Configuration(robot, q)
    ee = tq.FrameTask("end_effector", position_cost=[1.0, 1.0, 0.0], orientation_cost=0.0)
    ee.set_target(_moved(cfg, "end_effector", rng.uniform(-0.05, 0.05, 3) * [1.0, 1.0, 0.0]))
    stack = tq.Stack([[ee], [tq.PostureTask(cost=0.1)]])
    solver = tq.Solver(stack, method="sns", limits=_limits())
    v = solver.solve(cfg, DT)
    lb, ub = solver.layout.lb, solver.layout.ub
    assert np.all(v >= lb) and np.all(v <= ub)
    for level in solver.last_result.levels:
        assert 0.0 <= level.scale <= 1.0
        for j, side in zip(level.saturated_indices, level.sides, strict=True):
            if level is solver.last_result.levels[-1]:  # the last level's saturations stand
                assert v[j] == pytest.approx(ub[j] if side == "upper" else lb[j], abs=1e-9)
    # A joint on its upper position limit never moves further up.
    assert np.all(v[q >= q_max] <= 1e-12) and np.all(v[q <= -q_max] >= -1e-12)
    # Level 1 never does better than the QP's best within the box.
    A, b = solver.layout.level(0).weighted
    qp_v = tq.solve(stack, cfg, DT, limits=_limits(), solver="quadprog")
    assert np.linalg.norm(A @ v - b) >= np.linalg.norm(A @ qp_v - b) - 1e-7


# ----------------------------------------------------------------------- reports
def test_last_result_names_the_saturated_joints_and_the_scale():
    robot = tq.Robot.planar(n_links=3, link_length=0.4, v_max=[0.1, 2.0, 2.0])
    cfg = tq.Configuration(robot, np.array([0.4, 1.2, 1.0]))
    ee = tq.FrameTask("end_effector", position_cost=[1.0, 1.0, 0.0], orientation_cost=0.0)
    ee.set_target(_moved(cfg, "end_effector", np.array([0.004, 0.002, 0.0])))
    closed = tq.solve([[ee]], cfg, DT, method="nullspace")
    assert abs(closed[0]) > 0.1 and np.all(np.abs(closed[1:]) < 2.0)  # only joint 1 overshoots
    solver = tq.Solver(tq.Stack([[ee]]), method="sns", limits=[tq.VelocityLimit()])
    v = solver.solve(cfg, DT)
    level = solver.last_result.levels[0]
    # Joint 1 is slow: it saturates, the two others still do the whole task.
    assert level.saturated == ["joint1 (v[0])"] and level.scale == 1.0
    assert abs(v[0]) == pytest.approx(0.1)
    assert level.residual < 1e-9
    assert solver.last_result.method == "sns" and solver.last_result.qp_calls == 0
    assert any("joint1" in entry for entry in solver.last_result.active)


def test_scale_below_one_when_the_box_cannot_do_the_task():
    robot = tq.Robot.planar(n_links=2, link_length=0.5, v_max=0.2)
    cfg = tq.Configuration(robot, np.array([0.5, 0.5]))
    ee = tq.FrameTask("end_effector", position_cost=[1.0, 1.0, 0.0], orientation_cost=0.0)
    step = np.array([0.05, 0.03, 0.0])
    ee.set_target(_moved(cfg, "end_effector", step))
    solver = tq.Solver(tq.Stack([[ee]]), method="sns", limits=[tq.VelocityLimit()])
    v = solver.solve(cfg, DT)
    level = solver.last_result.levels[0]
    assert 0.0 < level.scale < 1.0
    # The task is scaled, not bent: the tip moves along the asked direction.
    A, b = solver.layout.level(0).weighted
    np.testing.assert_allclose(A @ v, level.scale * b, atol=1e-9)
    assert np.max(np.abs(v)) == pytest.approx(0.2)


def test_hard_equality_constraints_are_the_top_level():
    robot = tq.Robot.planar(n_links=5, link_length=0.4, v_max=1.0)
    cfg = tq.Configuration(robot, np.array([0.3, -0.4, 0.5, 0.2, -0.1]))
    hold = tq.FrameTask("link2", position_cost=[1.0, 1.0, 0.0], orientation_cost=0.0, name="hold")
    hold.set_target_from_configuration(cfg)
    ee = tq.FrameTask("end_effector", position_cost=[1.0, 1.0, 0.0], orientation_cost=0.0)
    ee.set_target(_moved(cfg, "end_effector", np.array([0.05, 0.0, 0.0])))
    solver = tq.Solver([[ee]], method="sns", limits=_limits(), constraints=[hold])
    v = solver.solve(cfg, DT)
    levels = solver.last_result.levels
    assert levels[0].label == "constraints" and levels[0].scale == 1.0
    rows = hold.compute_rows(cfg, DT)
    keep = rows.cost > 0
    np.testing.assert_allclose(rows.A[keep] @ v, rows.b[keep], atol=1e-10)


def test_hard_constraints_the_box_cannot_hold_raise():
    robot = tq.Robot.planar(n_links=2, link_length=0.5, v_max=0.01)
    cfg = tq.Configuration(robot, np.array([0.5, 0.5]))
    hold = tq.FrameTask("end_effector", position_cost=[1.0, 1.0, 0.0], orientation_cost=0.0)
    hold.set_target(_moved(cfg, "end_effector", np.array([0.05, 0.0, 0.0])))
    with pytest.raises(InfeasibleError, match="hard constraints cannot hold"):
        tq.solve(
            [[tq.PostureTask()]],
            cfg,
            DT,
            method="sns",
            limits=[tq.VelocityLimit()],
            constraints=[hold],
        )


# ------------------------------------------------------------------ what it refuses
def test_inequality_task_is_refused_by_name():
    box = tq.ComBoxTask(lower=[-1.0, -1.0, -1.0], upper=[1.0, 1.0, 1.0], name="com box")
    with pytest.raises(UnsupportedError, match=r"'com box'.*method='lexicographic'"):
        tq.Solver([[box], [tq.PostureTask()]], method="sns")


def test_inequality_constraint_is_refused_by_name():
    box = tq.ComBoxTask(lower=[-1.0, -1.0, -1.0], upper=[1.0, 1.0, 1.0], name="com box")
    with pytest.raises(UnsupportedError, match="inequality constraint 'com box'"):
        tq.Solver([[tq.PostureTask()]], method="sns", constraints=[box])


@pytest.mark.parametrize(
    "kwargs, words",
    [
        ({"fast_path": False}, ["fast_path", "optimal"]),
        ({"solver": "daqp"}, ["'daqp'", "lexicographic"]),
        ({"backend_options": {"x": 1}}, ["backend_options"]),
    ],
)
def test_qp_settings_are_refused(kwargs, words):
    with pytest.raises(UnsupportedError) as info:
        tq.Solver([[tq.PostureTask()]], method="sns", **kwargs)
    for word in words:
        assert word in str(info.value)


def test_sns_is_a_listed_method():
    from taskqp.solver import METHODS

    assert "sns" in METHODS
    with pytest.raises(tq.exceptions.UnknownMethodError, match="'sns'"):
        tq.Solver([[tq.PostureTask()]], method="snss")


def test_the_command_runs_a_scenario_with_sns_and_its_limits_hold(capsys):
    from taskqp.cli import main

    assert main(["run", "joint_limits", "--method", "sns", "--check"]) == 0
    out = capsys.readouterr().out
    assert "sns" in out and "VIOLATED" not in out


def test_damped_closed_form_where_nothing_binds():
    """With damping the increment is damped as the closed form's; the projectors stay truncated."""
    robot = tq.Robot.planar(n_links=5, link_length=0.4)
    cfg = tq.Configuration(robot, np.array([0.3, -0.4, 0.5, 0.2, -0.1]))
    ee = tq.FrameTask("end_effector", position_cost=[1.0, 1.0, 0.0], orientation_cost=0.0)
    ee.set_target(_moved(cfg, "end_effector", np.array([1e-3, -5e-4, 0.0])))
    stack = tq.Stack([[ee], [_posture(cfg)]])
    v = tq.solve(stack, cfg, DT, method="sns", limits=_limits(), damping=0.05)
    v_closed = solve_nullspace(stack, cfg, DT, damping=0.05)
    np.testing.assert_allclose(v, v_closed, rtol=0.0, atol=1e-10)
    assert np.abs(v - solve_nullspace(stack, cfg, DT)).max() > 1e-6  # the damping acts


def test_joint_space_stack_with_a_velocity_box():
    """No robot model: a plain q, LinearTask rows, joints named v[i]."""
    from taskqp.formulations.sns import solve_sns

    class Box(tq.limits.limit.Limit):
        def compute_bounds(self, configuration, dt):
            return -np.full(3, 0.5), np.full(3, 0.5)

    task = tq.LinearTask(np.array([[1.0, 1.0, 0.0], [0.0, 1.0, 1.0]]), [1.5, 0.2])
    v, result = solve_sns([[task]], np.zeros(3), DT, limits=[Box()])
    level = result.levels[0]
    assert np.all(np.abs(v) <= 0.5) and level.saturated and level.saturated[0].startswith("v[")
    s_ref, v_ref = _scale_then_min_norm(task.A, task.b, -np.full(3, 0.5), np.full(3, 0.5))
    assert level.scale == pytest.approx(s_ref, abs=1e-9)
    np.testing.assert_allclose(v, v_ref, atol=1e-7)


def test_talos_at_its_limits_keeps_the_soles_and_the_box(talos):
    """Hard soles (the top level) hold exactly while the hand's level saturates joints."""
    cfg = tq.Configuration(talos, _mid(talos))
    soles = []
    for name in ("left_sole_link", "right_sole_link"):
        sole = tq.FrameTask(name, name=name)
        sole.set_target_from_configuration(cfg)
        soles.append(sole)
    hand = tq.FrameTask("gripper_left_base_link", position_cost=1.0, orientation_cost=0.2)
    hand.set_target(_moved(cfg, "gripper_left_base_link", np.array([0.1, 0.05, 0.1])))
    com = tq.ComTask(cost=1.0)
    com.set_target(cfg.get_com_in_world())
    stack = tq.Stack([[com], [hand], [_posture(cfg)]])
    report = assert_sns_consistent(stack, cfg, DT, limits=_limits(), constraints=soles)
    assert report.labels[0] == "constraints" and report.scales[0] == 1.0
    assert any(report.saturated[2]), report  # the hand's level did saturate joints
    for sole in soles:
        rows = sole.compute_rows(cfg, DT)
        np.testing.assert_allclose(rows.A @ report.v, rows.b, atol=1e-9)


def test_mimic_fingers_the_same_with_pinocchio_mimic_joints_as_with_hard_couplings():
    """The Panda's gripper read as a Pinocchio mimic joint (nv 8) or as two joints held
    together by a hard coupling (nv 9, the coupling SNS's top level): one answer."""
    answers = {}
    for mimic in ("pinocchio", "coupling"):
        robot = tq.Robot.from_example("panda_with_fingers", mimic=mimic)
        cfg = tq.Configuration(robot)
        tip = tq.FrameTask("panda_leftfinger", position_cost=1.0, orientation_cost=0.0)
        tip.set_target(_moved(cfg, "panda_leftfinger", np.array([0.005, 0.002, -0.003])))
        solver = tq.Solver([[tip], [tq.PostureTask(cost=0.1)]], method="sns", limits=_limits())
        v = solver.solve(cfg, DT)
        assert any(solver.last_result.active)  # a finger is at its limit: the box binds
        answers[mimic] = v
    pinocchio, coupled = answers["pinocchio"], answers["coupling"]
    np.testing.assert_allclose(coupled[:8], pinocchio, atol=1e-9)
    assert coupled[8] == pytest.approx(coupled[7], abs=1e-12)  # the fingers move together


def test_the_helper_fails_when_a_check_fails():
    """assert_sns_consistent is not vacuous: each of its three checks can fail the report."""
    from dataclasses import replace

    cfg, stack = _multi_task_case(2)
    report = sns_check(stack, cfg, DT, limits=_limits())
    assert report.consistent and report.first_difference is not None
    assert not replace(report, limit_violation=1e-3).consistent
    assert not replace(report, first_difference=(0, -1e-3)).consistent  # SNS better than QP
    assert not replace(report, closed_form_difference=1e-3).consistent
    assert "BROKEN" in str(replace(report, limit_violation=1e-3))
