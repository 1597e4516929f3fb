"""Mimic joints: Pinocchio's (the Panda's fingers) and hard couplings (Alex's hands).

Cross-checks: the mimic model's kinematics against the plain model's at the
coupled configuration; the Pinocchio path against the coupling path and against
a plain robot with a hand-written hard JointCouplingTask, velocities mapped by
``v_plain = G v_mimic``; Jacobians against finite differences.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from _fd import random_configuration, tangent_central_difference

import taskqp as tq
from taskqp.exceptions import InvalidInputError, MimicError
from taskqp.mimic import read_mimic_tags, tangent_map
from taskqp.robot import example_robot_data_dir

DT = 0.01
PANDA_URDF = "panda_description/urdf/panda.urdf"
ALEX_URDF = "alex_description/urdf/alex_psyonic_hands.urdf"
ARM = [f"panda_joint{i}" for i in range(1, 8)]


def urdf(rel: str) -> Path:
    return example_robot_data_dir() / rel


@pytest.fixture(scope="module")
def mimic_panda() -> tq.Robot:
    return tq.Robot.from_example("panda_with_fingers", mimic=True)


@pytest.fixture(scope="module")
def plain_panda() -> tq.Robot:
    return tq.Robot.from_example("panda_with_fingers")


@pytest.fixture(scope="module")
def coupled_panda() -> tq.Robot:
    return tq.Robot.from_example("panda_with_fingers", mimic="coupling")


@pytest.fixture(scope="module")
def alex() -> tq.Robot:
    return tq.Robot.from_urdf(urdf(ALEX_URDF), mimic=True)


def q_of(robot: tq.Robot, q: np.ndarray, joint: str) -> float:
    return float(q[robot.model.joints[robot.joint_id(joint)].idx_q])


def plain_q(q_mimic: np.ndarray, multiplier: float = 1.0, offset: float = 0.0) -> np.ndarray:
    """The plain Panda's q (nq 9) for the mimic Panda's q (nq 8)."""
    return np.concatenate([q_mimic, [multiplier * q_mimic[7] + offset]])


def panda_variant(tmp_path: Path, upper: float, multiplier: float, offset: float) -> Path:
    """The Panda's URDF with finger 2's upper limit and mimic tag changed."""
    tree = ET.parse(urdf(PANDA_URDF))
    for joint in tree.getroot().findall("joint"):
        if joint.get("name") == "panda_finger_joint2":
            joint.find("limit").set("upper", str(upper))
            tag = joint.find("mimic")
            tag.set("multiplier", str(multiplier))
            tag.set("offset", str(offset))
    path = tmp_path / "panda_variant.urdf"
    tree.write(path)
    return path


def some_q(robot: tq.Robot, seed: int = 3) -> np.ndarray:
    return robot.couple(random_configuration(robot, np.random.default_rng(seed)))


# ----------------------------------------------------------------- loading
def test_panda_fingers_are_pinocchio_mimic_joints(mimic_panda, plain_panda):
    assert mimic_panda.mimic_mode == "pinocchio"
    assert (mimic_panda.nq, mimic_panda.nv) == (plain_panda.nq - 1, plain_panda.nv - 1)
    assert [m.joint for m in mimic_panda.mimic_joints] == ["panda_finger_joint2"]
    assert mimic_panda.couplings == ()
    assert "mimic='pinocchio'" in repr(mimic_panda)
    assert "JointModelMimic" in mimic_panda.mimic_note
    assert plain_panda.mimic_mode == "none"


def test_alex_hands_fall_back_to_couplings(alex):
    """Pinocchio refuses Alex's tags (they name 'index_q1' for both hands): couplings."""
    assert alex.mimic_mode == "coupling"
    assert "refuses" in alex.mimic_note
    assert "'index_q1' read as 'Left_index_q1'" in alex.mimic_note
    by_joint = {m.joint: m for m in alex.couplings}
    assert by_joint["Right_index_q2"].primary == "Right_index_q1"
    assert by_joint["Left_pinky_q2"].multiplier == pytest.approx(1.05851325)
    assert by_joint["Left_pinky_q2"].offset == pytest.approx(0.72349796)
    # q0 sits on every coupling (neutral would put q2 = 0, off its offset)
    for m in alex.couplings:
        assert q_of(alex, alex.q0, m.joint) == pytest.approx(
            m.multiplier * q_of(alex, alex.q0, m.primary) + m.offset, abs=1e-15
        )


def test_mimicking_limits_fold_into_the_primary(alex, mimic_panda, tmp_path):
    # Alex: q2 = 1.0585 q1 + 0.7235 <= 2.6586 caps q1 below its own 2.0944.
    m = next(c for c in alex.couplings if c.joint == "Left_index_q2")
    iq = alex.model.joints[alex.joint_id("Left_index_q1")].idx_q
    assert alex.model.upperPositionLimit[iq] == pytest.approx((2.6586 - m.offset) / m.multiplier)
    assert alex.model.lowerPositionLimit[iq] == pytest.approx(0.0)
    # Negative multiplier and an offset: q2 = 0.04 − q1 in [0, 0.03] → q1 in [0.01, 0.04].
    robot = tq.Robot.from_urdf(panda_variant(tmp_path, 0.03, -1.0, 0.04), mimic=True)
    assert robot.mimic_mode == "pinocchio"
    np.testing.assert_allclose(robot.model.lowerPositionLimit[7], 0.01, atol=1e-15)
    np.testing.assert_allclose(robot.model.upperPositionLimit[7], 0.04, atol=1e-15)
    # the Panda's own fingers share limits: nothing to fold
    assert mimic_panda.model.upperPositionLimit[7] == pytest.approx(0.04)


def test_talos_and_romeo_tags_become_couplings():
    talos = tq.Robot.from_example("talos_full", mimic=True)
    assert talos.mimic_mode == "coupling" and len(talos.couplings) == 12
    romeo = tq.Robot.from_urdf(urdf("romeo_description/urdf/romeo.urdf"), mimic=True)
    assert romeo.mimic_mode == "coupling"
    thumb = next(m for m in romeo.couplings if m.joint == "LThumb1")
    assert (thumb.primary, thumb.multiplier) == ("LHand", -1.0)


def test_locking_one_joint_of_a_group_locks_the_group(mimic_panda, alex):
    arm_only = mimic_panda.lock_joints(["panda_finger_joint1"])
    assert (arm_only.nq, arm_only.mimic_mode) == (7, "none")
    assert "locked" in arm_only.mimic_note
    fewer = alex.lock_joints(["Left_index_q2"])
    assert not fewer.model.existJointName("Left_index_q1")
    assert fewer.mimic_mode == "coupling" and len(fewer.couplings) == 7
    # the default Panda locks the fingers, mimic or not
    assert tq.Robot.from_example("panda", mimic=True).mimic_mode == "none"


# ------------------------------------------------------------------ errors
def test_no_mimic_tag_is_a_clear_error():
    with pytest.raises(MimicError, match="no <mimic> tag"):
        tq.Robot.from_example("ur5", mimic=True)
    assert issubclass(MimicError, InvalidInputError)


@pytest.mark.parametrize(
    ("attributes", "message"),
    [
        ({"multiplier": "two"}, "multiplier='two' is not a number"),
        ({"joint": "panda_finger_joint9"}, "not a joint of the URDF; nearest: 'panda_finger_joint"),
        ({"joint": ""}, "has no joint= attribute"),
        ({"joint": "panda_finger_joint2"}, "names the joint itself"),
        ({"joint": "panda_hand_joint"}, "a 'fixed' joint; the joint followed must be"),
    ],
)
def test_bad_tags_are_clear_errors(tmp_path, attributes, message):
    tree = ET.parse(urdf(PANDA_URDF))
    for joint in tree.getroot().findall("joint"):
        if joint.get("name") == "panda_finger_joint2":
            for key, value in attributes.items():
                joint.find("mimic").set(key, value)
    path = tmp_path / "bad.urdf"
    tree.write(path)
    with pytest.raises(MimicError, match=message):
        read_mimic_tags(path)
    with pytest.raises(MimicError, match=message):
        tq.Robot.from_urdf(path, mimic=True)


def test_bad_mimic_choice_and_forced_pinocchio_are_clear_errors():
    with pytest.raises(MimicError, match="'pinocchio' or 'coupling'"):
        tq.Robot.from_example("panda_with_fingers", mimic="yes")
    with pytest.raises(MimicError, match=r"mimic='pinocchio'.*refuses"):
        tq.Robot.from_urdf(urdf(ALEX_URDF), mimic="pinocchio")


def test_limits_no_primary_position_satisfies(tmp_path):
    # q2 = q1 + 0.05 with q2 <= 0.04 needs q1 <= -0.01, below q1's own lower limit 0.
    with pytest.raises(MimicError, match="cannot stay inside its limits"):
        tq.Robot.from_urdf(panda_variant(tmp_path, 0.04, 1.0, 0.05), mimic=True)


# --------------------------------------------------------------- kinematics
def test_mimic_kinematics_equal_the_plain_model_at_the_coupled_q(mimic_panda, plain_panda):
    q = some_q(mimic_panda)
    a, b = tq.Configuration(mimic_panda, q), tq.Configuration(plain_panda, plain_q(q))
    for frame in ("panda_leftfinger", "panda_rightfinger", "panda_hand_tcp"):
        np.testing.assert_allclose(
            a.get_transform_frame_to_world(frame).homogeneous,
            b.get_transform_frame_to_world(frame).homogeneous,
            atol=1e-14,
        )
        # J_mimic = J_plain G: the plain Jacobian with the mimic column folded in
        G = tangent_map(mimic_panda.model)
        np.testing.assert_allclose(a.get_frame_jacobian(frame), b.get_frame_jacobian(frame) @ G)


@pytest.mark.parametrize("which", ["mimic_panda", "alex"])
def test_task_jacobians_against_finite_differences(request, which):
    robot = request.getfixturevalue(which)
    rng = np.random.default_rng(11)
    q = some_q(robot, 5)
    start = tq.Configuration(robot, some_q(robot, 6))
    frames = (
        ["panda_rightfinger", "panda_leftfinger"]
        if which == "mimic_panda"
        else ["Left_index_anchor", "Left_index_L2"]
    )
    tasks: list = []
    for frame in frames:
        task = tq.FrameTask(frame, position_cost=1.0, orientation_cost=0.5)
        pose = start.get_transform_frame_to_world(frame)
        task.set_target(pose * pin.exp6(pin.Motion(0.2 * rng.standard_normal(6))))
        tasks.append(task)
    relative = tq.RelativeFrameTask(frames[0], frames[1])
    relative.set_target(pin.SE3.Identity())
    com = tq.ComTask()
    com.set_target(np.zeros(3))
    for task in [*tasks, relative, com]:
        J = task.compute_jacobian(tq.Configuration(robot, q))
        J_fd = tangent_central_difference(
            robot, q, lambda qq, t=task: t.compute_error(tq.Configuration(robot, qq))
        )
        np.testing.assert_allclose(J, J_fd, atol=1e-6, err_msg=task.name)
        assert np.abs(J).max() > 0


@pytest.mark.parametrize("which", ["mimic_panda", "alex"])
def test_cost_gradients_against_finite_differences(request, which):
    """Pinocchio's kinematic Hessians refuse mimic joints: the manipulability gradient
    takes its finite-difference Jacobian derivatives there, and must still be right."""
    robot = request.getfixturevalue(which)
    frame = "panda_rightfinger" if which == "mimic_panda" else "Left_index_anchor"
    q = some_q(robot, 8)
    for cost in (
        tq.ManipulabilityCost(frame, rows=[0, 1, 2]),
        tq.JointLimitCost(),
        tq.PostureCost(),
    ):
        g = cost.gradient(tq.Configuration(robot, q))
        g_fd = tangent_central_difference(
            robot, q, lambda qq, c=cost: c.value(tq.Configuration(robot, qq))
        )
        np.testing.assert_allclose(g, g_fd.reshape(-1), atol=1e-6, err_msg=type(cost).__name__)
        assert np.abs(g).max() > 1e-6


def test_layout_rows_equal_the_tasks_rows_on_the_mimic_model(mimic_panda):
    """The kernel's frame batch writes the rows of frames no mimic joint moves (the hand,
    finger 1); finger 2's come from the task (Pinocchio folds its column)."""
    cfg = tq.Configuration(mimic_panda, some_q(mimic_panda))
    tasks = []
    for frame in ("panda_rightfinger", "panda_leftfinger", "panda_hand_tcp"):
        task = tq.FrameTask(frame)
        task.set_target(pin.SE3(np.eye(3), np.array([0.4, 0.1, 0.5])))
        tasks.append(task)
    solver = tq.Solver([tasks])
    solver.solve(cfg, DT)
    layout = solver.layout
    assert [blk.task.frame for blk in layout._framed] == ["panda_leftfinger", "panda_hand_tcp"]
    expected = np.vstack([t.compute_jacobian(cfg) for t in tasks])
    np.testing.assert_allclose(layout.level(0).A, expected, atol=1e-12)
    b = np.concatenate([-t.gain / DT * t.compute_error(cfg) for t in tasks])
    np.testing.assert_allclose(layout.level(0).b, b, atol=1e-10)


def test_collision_rows_are_the_plain_rows_mapped(mimic_panda, plain_panda):
    """Damper rows over data.J's nvExtended columns, then onto v: the plain rows times G."""
    q = mimic_panda.q0.copy()
    q[7] = 0.02
    G = tangent_map(mimic_panda.model)
    finger = tq.Configuration(mimic_panda, q).get_transform_frame_to_world("panda_rightfinger")
    # a ball just outside the right finger, on its opening side
    ball = tq.Sphere(finger.translation - 0.05 * finger.rotation[:, 1], 0.02, name="ball")
    rows = []
    for robot, qq in ((mimic_panda, q), (plain_panda, plain_q(q))):
        task = tq.CollisionAvoidanceTask([ball], self_collision=False, influence_distance=0.1)
        rows.append(task.compute_bounds(tq.Configuration(robot, qq), DT))
    mimic, plain = rows
    assert np.abs(plain.A[:, 8]).max() > 1e-3  # finger 2's column moves a pair inside dᵢ
    np.testing.assert_allclose(mimic.A, plain.A @ G, atol=1e-12)
    np.testing.assert_allclose(mimic.lower, plain.lower, atol=1e-12)


# ------------------------------------------------------- behaviour in a loop
def _hold_hand_open_finger(robot: tq.Robot, finger: str, hand: str, q: np.ndarray, reach: float):
    """A hard hold of ``hand`` and a task asking ``finger`` to move ``reach`` (m) sideways."""
    cfg = tq.Configuration(robot, q)
    hold = tq.FrameTask(hand)
    hold.set_target_from_configuration(cfg)
    pose = cfg.get_transform_frame_to_world(finger)
    task = tq.FrameTask(finger, position_cost=1.0, orientation_cost=0.0)
    target = pose.copy()
    target.translation = pose.translation + reach * pose.rotation[:, 1]
    task.set_target(target)
    return cfg, hold, task


@pytest.mark.parametrize(
    ("upper", "multiplier", "offset", "reach", "stop"),
    [
        # finger 2 opens along −y of its own frame: reach < 0 opens it
        (0.03, 1.0, 0.0, -0.1, 0.03),  # q2 = q1 <= 0.03: q1 stops at 0.03, not its own 0.04
        (0.03, -1.0, 0.04, -0.1, 0.01),  # q2 = 0.04 − q1 <= 0.03: q1 stops at 0.01
    ],
)
@pytest.mark.parametrize("method", ["lexicographic", "weighted"])
def test_finger_task_never_breaks_the_mimicking_limit_pinocchio(
    tmp_path, plain_panda, upper, multiplier, offset, reach, stop, method
):
    robot = tq.Robot.from_urdf(panda_variant(tmp_path, upper, multiplier, offset), mimic=True)
    q = plain_panda.q0[:8].copy()  # the SRDF's posture (neutral is outside joint 4's range)
    q[7] = 0.02
    cfg, hold, task = _hold_hand_open_finger(robot, "panda_rightfinger", "panda_hand", q, reach)
    solver = tq.Solver(
        [[task]],
        method=method,
        constraints=[hold],
        limits=[tq.ConfigurationLimit(gain=0.5), tq.VelocityLimit()],
    )
    plain = tq.Configuration(plain_panda)
    for _ in range(300):
        cfg.integrate_inplace(solver.solve(cfg, DT), DT)
        q2 = multiplier * cfg.q[7] + offset
        assert -1e-9 <= q2 <= upper + 1e-9
        assert 0.0 - 1e-9 <= cfg.q[7] <= 0.04 + 1e-9
    assert cfg.q[7] == pytest.approx(stop, abs=1e-6)  # driven onto the folded limit
    # the mimicking link is where the plain model puts finger 2 at q2
    plain.update(plain_q(cfg.q, multiplier, offset))
    np.testing.assert_allclose(
        cfg.get_transform_frame_to_world("panda_rightfinger").homogeneous,
        plain.get_transform_frame_to_world("panda_rightfinger").homogeneous,
        atol=1e-12,
    )


def _curl_target(robot: tq.Robot, frame: str, q1: str, past: float) -> pin.SE3:
    """Where ``frame`` would be with ``q1`` ``past`` rad beyond its folded upper limit."""
    q = robot.q0.copy()
    iq = robot.model.joints[robot.joint_id(q1)].idx_q
    q[iq] = robot.model.upperPositionLimit[iq] + past
    return tq.Configuration(robot, robot.couple(q)).get_transform_frame_to_world(frame)


def _alex_finger_solver(
    alex: tq.Robot, cfg: tq.Configuration, method: str, past: float, gain: float = 1.0
):
    hold = tq.FrameTask("LeftGripperYawLink")  # the palm: only the fingers move
    hold.set_target_from_configuration(cfg)
    tip = tq.FrameTask("Left_index_anchor", gain=gain)  # a pose the finger passes through
    tip.set_target(_curl_target(alex, "Left_index_anchor", "Left_index_q1", past))
    if method == "nullspace":
        return tq.Solver([[hold], [tip]], method=method), tip
    limits = [tq.ConfigurationLimit(gain=0.5), tq.VelocityLimit()]
    stack = [[tip], [tq.PostureTask(cost=1e-4)]]
    return tq.Solver(stack, method=method, constraints=[hold], limits=limits), tip


def _coupled(alex: tq.Robot, q: np.ndarray, joint: str) -> tuple[float, float, float]:
    """``(q_primary, q_joint, q_joint − (multiplier q_primary + offset))``."""
    m = next(c for c in alex.couplings if c.joint == joint)
    q1, q2 = q_of(alex, q, m.primary), q_of(alex, q, joint)
    return q1, q2, q2 - m.follow(q1)


@pytest.mark.parametrize("method", ["lexicographic", "weighted"])
def test_fingertip_task_moves_alex_coupled_joints_together(alex, method):
    # q0 (neutral, each q2 on its coupling) with the index half a radian below its limit:
    # the tip's pose error then stays well below π (the log does not wrap)
    q = alex.q0.copy()
    iq = alex.model.joints[alex.joint_id("Left_index_q1")].idx_q
    q[iq] = alex.model.upperPositionLimit[iq] - 0.5
    cfg = tq.Configuration(alex, alex.couple(q))
    solver, _ = _alex_finger_solver(alex, cfg, method, 0.05)  # a pose just past the limit
    upper_q2 = 2.6586  # Left_index_q2's own limit in the URDF
    start = _coupled(alex, cfg.q, "Left_index_q2")[0]
    for step in range(400):
        cfg.integrate_inplace(solver.solve(cfg, DT), DT)
        q1, q2, off = _coupled(alex, cfg.q, "Left_index_q2")
        assert abs(off) <= 1e-9, step
        assert q2 <= upper_q2 + 1e-9, step
    # the tip pulled the finger past what q2 allows: q1 stops where q2 meets its limit
    m = next(c for c in alex.couplings if c.joint == "Left_index_q2")
    assert q1 > start + 0.4
    assert q1 == pytest.approx((upper_q2 - m.offset) / m.multiplier, abs=1e-4)
    assert q2 == pytest.approx(upper_q2, abs=1e-4)
    # every other coupling held too
    for c in alex.couplings:
        assert abs(_coupled(alex, cfg.q, c.joint)[2]) <= 1e-9


def test_closed_form_puts_alex_back_on_its_couplings_in_one_step(alex):
    cfg = tq.Configuration(alex, pin.neutral(alex.model))  # every q2 = 0: off its coupling
    assert abs(_coupled(alex, cfg.q, "Left_index_q2")[2]) > 0.7
    # a gentle tip gain: its first step is linearised off the couplings
    upper = alex.model.upperPositionLimit[alex.model.joints[alex.joint_id("Left_index_q1")].idx_q]
    # a pose the finger passes through at q1 = 0.6 rad (no limits here)
    solver, tip = _alex_finger_solver(alex, cfg, "nullspace", 0.6 - upper, gain=0.5)
    first = np.linalg.norm(tip.compute_error(cfg))
    for step in range(100):
        cfg.integrate_inplace(solver.solve(cfg, DT), DT)
        for c in alex.couplings:
            assert abs(_coupled(alex, cfg.q, c.joint)[2]) <= 1e-9, (step, c.joint)
    assert np.linalg.norm(tip.compute_error(cfg)) < 1e-9 * first  # the tip got there


def test_ik_on_alex_keeps_the_couplings(alex):
    tip = tq.FrameTask("Left_index_anchor")
    tip.set_target(_curl_target(alex, "Left_index_anchor", "Left_index_q1", -0.8))
    result = tq.ik.solve(alex, [[tip], [tq.PostureTask(cost=1e-3)]], seed=1, max_iterations=100)
    for m in alex.couplings:
        assert q_of(alex, result.q, m.joint) == pytest.approx(
            m.multiplier * q_of(alex, result.q, m.primary) + m.offset, abs=1e-8
        )
    assert result.error(tip.name, "position") < 1e-3


# ------------------------------------------- mimic joints vs hard couplings
def _panda_stack(robot: tq.Robot, q: np.ndarray):
    """A stack whose answer is unique (rank 8 over the mimic Panda's 8 DoF)."""
    cfg = tq.Configuration(robot, q)
    rng = np.random.default_rng(2)
    tasks = []
    for frame in ("panda_rightfinger", "panda_leftfinger", "panda_link4"):
        task = tq.FrameTask(frame, position_cost=1.0, orientation_cost=0.3)
        pose = cfg.get_transform_frame_to_world(frame)
        task.set_target(pose * pin.exp6(pin.Motion(0.05 * rng.standard_normal(6))))
        tasks.append(task)
    return [[tasks[0]], tasks[1:]]


@pytest.mark.parametrize(
    ("method", "solver_name"),
    [
        ("lexicographic", None),
        ("lexicographic", "daqp"),
        ("weighted", None),
        ("weighted", "daqp"),
        ("nullspace", None),
    ],
)
def test_mimic_joints_equal_hard_couplings(
    mimic_panda, plain_panda, coupled_panda, method, solver_name
):
    q = some_q(mimic_panda)
    G = tangent_map(mimic_panda.model)
    closed = method == "nullspace"
    limits = None if closed else [tq.ConfigurationLimit(), tq.VelocityLimit()]
    kwargs = {} if closed else {"solver": solver_name}
    v_mimic = tq.solve(
        _panda_stack(mimic_panda, q),
        tq.Configuration(mimic_panda, q),
        DT,
        method,
        limits=limits,
        **kwargs,
    )
    # the coupling path: the robot's couplings are added as hard constraints
    v_coupled = tq.solve(
        _panda_stack(coupled_panda, plain_q(q)),
        tq.Configuration(coupled_panda, plain_q(q)),
        DT,
        method,
        limits=limits,
        **kwargs,
    )
    np.testing.assert_allclose(v_coupled, G @ v_mimic, atol=1e-8)
    if closed:
        return
    # a plain robot with the same coupling written by hand
    coupling = tq.JointCouplingTask(["panda_finger_joint2", "panda_finger_joint1"], [1.0, -1.0])
    v_plain = tq.solve(
        _panda_stack(plain_panda, plain_q(q)),
        tq.Configuration(plain_panda, plain_q(q)),
        DT,
        method,
        limits=limits,
        constraints=[coupling],
        **kwargs,
    )
    np.testing.assert_allclose(v_plain, G @ v_mimic, atol=1e-8)


@pytest.mark.parametrize("method", ["lexicographic", "weighted"])
def test_compiled_kernel_on_the_mimic_panda(mimic_panda, method):
    """The default (compiled) step on a mimic model equals the Python reference, over a run.

    Kept for when the kernel computes the kinematics itself: it must fold the mimic
    columns as Pinocchio does.
    """
    q = some_q(mimic_panda)
    cfg_k, cfg_p = tq.Configuration(mimic_panda, q), tq.Configuration(mimic_panda, q)
    stack = _panda_stack(mimic_panda, q)
    limits = [tq.ConfigurationLimit(), tq.VelocityLimit()]
    compiled = tq.Solver(stack, method=method, limits=limits)
    reference = tq.Solver(stack, method=method, limits=limits, solver="daqp")
    for _ in range(20):
        v_k, v_p = compiled.solve(cfg_k, DT), reference.solve(cfg_p, DT)
        np.testing.assert_allclose(v_k, v_p, atol=1e-8)
        cfg_k.integrate_inplace(v_k, DT)
        cfg_p.integrate_inplace(v_p, DT)
    assert np.abs(cfg_k.q - q).max() > 1e-3


# ------------------------------------------------------------------ viewer
def test_viewer_places_mimicking_links(mimic_panda, plain_panda):
    from taskqp.viewer import visual_geometry

    q = some_q(mimic_panda)
    placed = []
    for robot, qq in ((mimic_panda, q), (plain_panda, plain_q(q))):
        geom = visual_geometry(robot)
        data, gdata = robot.model.createData(), geom.createData()
        pin.forwardKinematics(robot.model, data, qq)
        pin.updateGeometryPlacements(robot.model, data, geom, gdata)
        names = [o.name for o in geom.geometryObjects]
        placed.append(gdata.oMg[names.index("panda_rightfinger_0")].homogeneous)
    np.testing.assert_allclose(placed[0], placed[1], atol=1e-14)


# -------------------------------------------------------------- reporting
def test_info_says_how_mimic_joints_are_read(capsys):
    from taskqp.cli import main
    from taskqp.mimic import pinocchio_reads_mimic

    assert main(["info"]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if x.startswith("mimic joints"))
    assert ("JointModelMimic" in line) == pinocchio_reads_mimic()
    assert pinocchio_reads_mimic("3.4.0") and pinocchio_reads_mimic("4.1.0")
    assert not pinocchio_reads_mimic("3.3.1") and not pinocchio_reads_mimic("2.7.0")


def test_an_older_pinocchio_falls_back_to_couplings(monkeypatch):
    """Before 3.4 Pinocchio reads no mimic joints: the Panda's fingers become couplings."""
    import taskqp.robot

    monkeypatch.setattr(taskqp.robot, "pinocchio_reads_mimic", lambda: False)
    robot = tq.Robot.from_example("panda_with_fingers", mimic=True)
    assert (robot.mimic_mode, robot.nq) == ("coupling", 9)
    assert "needs >= 3.4" in robot.mimic_note
    assert [(m.joint, m.primary) for m in robot.couplings] == [
        ("panda_finger_joint2", "panda_finger_joint1")
    ]
    with pytest.raises(MimicError, match=r"needs >= 3\.4"):
        tq.Robot.from_example("panda_with_fingers", mimic="pinocchio")


def test_self_collision_rates_match_finite_differences(mimic_panda, plain_panda):
    """Self pairs whose rows read finger 2's data.J column: each row's A v is the pair
    distance's rate along v (central differences of coal's distances)."""
    from test_collision import _check_rate

    q = np.array([0.0, 0.2, 0.0, -2.6, 0.0, 2.9, 0.8, 0.03])
    cfg = tq.Configuration(mimic_panda, q)
    task = tq.CollisionAvoidanceTask(influence_distance=0.15, gain=0.5)
    pairs = task.active_pairs(cfg)
    assert any("finger" in p.first + p.second for p in pairs)
    assert _check_rate(task, cfg, np.random.default_rng(4)) >= 1
    # and they equal the plain model's rows with finger 2's column folded in
    plain = tq.CollisionAvoidanceTask(influence_distance=0.15, gain=0.5)
    G = tangent_map(mimic_panda.model)
    a = task.compute_bounds(cfg, DT)
    b = plain.compute_bounds(tq.Configuration(plain_panda, plain_q(q)), DT)
    m = len(pairs)
    np.testing.assert_allclose(a.A[:m], b.A[:m] @ G, atol=1e-10)


# ------------------------------------------------------------------- pickling
def test_pickled_mimic_robot_is_rebuilt_and_solves_in_workers(mimic_panda):
    """Pinocchio 4.1 unpickles a JointModelMimic into a model whose kinematics crash:
    the robot travels as its URDF recipe, so batch IK with worker processes works."""
    import pickle

    locked = mimic_panda.lock_joints(["panda_joint1"])
    for robot in (mimic_panda, locked):
        copy = pickle.loads(pickle.dumps(robot))
        assert (copy.nq, copy.mimic_mode) == (robot.nq, "pinocchio")
        for name in ("lowerPositionLimit", "upperPositionLimit", "velocityLimit"):
            np.testing.assert_array_equal(getattr(copy.model, name), getattr(robot.model, name))
        q = some_q(robot)
        a, b = tq.Configuration(robot, q), tq.Configuration(copy, q)
        for frame in ("panda_rightfinger", "panda_hand_tcp"):
            np.testing.assert_array_equal(
                a.get_transform_frame_to_world(frame).homogeneous,
                b.get_transform_frame_to_world(frame).homogeneous,
            )
    rng = np.random.default_rng(5)
    targets = [
        tq.Configuration(mimic_panda, some_q(mimic_panda, int(s))).get_transform_frame_to_world(
            "panda_rightfinger"
        )
        for s in rng.integers(0, 1000, 4)
    ]
    stack = [[tq.FrameTask("panda_rightfinger")]]
    one = tq.ik.solve_batch(mimic_panda, stack, targets, q_init="random", seed=3, workers=1)
    two = tq.ik.solve_batch(mimic_panda, stack, targets, q_init="random", seed=3, workers=2)
    assert one.success_rate == 1.0
    for r1, r2 in zip(one.results, two.results, strict=True):
        np.testing.assert_allclose(r1.q, r2.q, atol=1e-12)


def test_a_mimic_model_given_in_code_refuses_to_pickle(mimic_panda):
    """Without a URDF to rebuild it from, pickling would hand a worker a crashing model."""
    import pickle

    from taskqp.exceptions import UnsupportedError

    robot = tq.Robot(mimic_panda.model, mimic_panda.q0)
    assert (
        robot.mimic_mode == "pinocchio" and robot.mimic_joints[0].primary == "panda_finger_joint1"
    )
    with pytest.raises(UnsupportedError, match="from_urdf"):
        pickle.dumps(robot)


def test_a_start_off_the_couplings_is_named_when_infeasible(alex):
    from taskqp.exceptions import InfeasibleError

    q = pin.neutral(alex.model)  # every q2 = 0, 0.72 rad off its coupling
    assert alex.coupling_error(q)[0] == pytest.approx(0.72349796)
    assert alex.coupling_error(alex.q0) == (0.0, "")
    solver = tq.Solver([[tq.PostureTask()]], limits=[tq.VelocityLimit()])
    with pytest.raises(InfeasibleError, match=r"off its mimic couplings.*robot\.couple\(q\)"):
        solver.solve(tq.Configuration(alex, q), DT)
    solver.solve(tq.Configuration(alex), DT)  # from q0 (coupled) it is feasible
