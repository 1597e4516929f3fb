"""Traps a new user (often coming from Pink) reported, each now a meaning or a specific error.

Degrees where radians go, a Robot where a configuration goes, a single limit or
task where a list goes, Pink's spellings (``Configuration(model, data, q)``,
``ConfigurationLimit(model, config_limit_gain=...)``, ``transform_target_to_world``,
``solve_ik``'s argument order), and three messages that did not say enough (an
unknown backend name, two constraints of the same name in conflict, a folder
given as a URDF file). Every error is checked to be a ``TaskqpError`` that names
the culprit and says what to write instead.
"""

from __future__ import annotations

import copy
import pickle
import shutil

import numpy as np
import pytest

import taskqp as tq
from taskqp import exceptions as ex
from taskqp import ik
from taskqp.configuration import TURN
from taskqp.limits import ConfigurationLimit, VelocityLimit
from taskqp.robot import example_robot_data_dir

DT = 0.01


def _raises(expected: type[Exception], call, *fragments: str) -> str:
    """Run ``call``; it must raise ``expected`` (a TaskqpError) whose message has ``fragments``."""
    with pytest.raises(expected) as info:
        call()
    assert isinstance(info.value, ex.TaskqpError), type(info.value)
    message = str(info.value)
    for fragment in fragments:
        assert fragment in message, f"{fragment!r} missing from: {message}"
    assert "np.float64" not in message, message
    return message


def _first_far_joint(robot: tq.Robot, q: np.ndarray) -> tuple[int, str, float, float]:
    """(q index, joint name, value, limit) of the first revolute joint over a turn outside.

    Worked out here from the model directly, independently of the library's check.
    """
    model = robot.model
    for j in range(1, model.njoints):
        joint = model.joints[j]
        if joint.nq != 1 or not joint.shortname().startswith("JointModelR"):
            continue
        i = joint.idx_q
        lo, hi = model.lowerPositionLimit[i], model.upperPositionLimit[i]
        if q[i] < lo - 2 * np.pi:
            return i, model.names[j], q[i], lo
        if q[i] > hi + 2 * np.pi:
            return i, model.names[j], q[i], hi
    raise AssertionError("no joint is a turn outside its limits")


# ------------------------------------------------------------------ 1. degrees
def test_q_in_degrees_is_refused_naming_the_joint_and_the_fix(panda):
    q_deg = np.rad2deg(panda.q0)
    i, joint, value, limit = _first_far_joint(panda, q_deg)
    message = _raises(
        ex.ConfigurationError,
        lambda: tq.Configuration(panda, q_deg),
        f"q[{i}]",
        repr(joint),
        f"{value:.6g} rad",
        f"{abs(value - limit):.6g} rad below its lower limit {limit:.6g}",
        "more than a turn",
        "looks like degrees",
        "np.deg2rad",
    )
    # The hint is right: converted, the same vector is accepted and is q0 again.
    cfg = tq.Configuration(panda, np.deg2rad(q_deg))
    np.testing.assert_allclose(cfg.q, panda.q0, atol=1e-12)
    # update() refuses it too, and leaves the configuration where it was.
    before = cfg.q.copy()
    with pytest.raises(ex.ConfigurationError, match=r"np\.deg2rad"):
        cfg.update(q_deg)
    np.testing.assert_array_equal(cfg.q, before)
    assert "panda_joint2" in message  # the reported case: -45 "rad" on a [-1.76, 1.76] joint


def test_the_threshold_is_one_turn_past_the_limit_on_either_side(panda):
    lo, hi = panda.model.lowerPositionLimit[1], panda.model.upperPositionLimit[1]
    for edge, sign in ((lo - TURN, -1.0), (hi + TURN, 1.0)):
        q = panda.q0.copy()
        q[1] = edge - sign * 1e-6  # just within a turn: a start outside the limits, allowed
        cfg = tq.Configuration(panda, q)
        assert cfg.q[1] == q[1]
        q[1] = edge + sign * 1e-6  # just past it: refused
        side = "below its lower" if sign < 0 else "above its upper"
        _raises(ex.ConfigurationError, lambda c=cfg, q=q: c.update(q), "'panda_joint2'", side)


def test_a_q_that_is_not_degrees_gets_the_joint_order_hint(panda):
    # One wrong entry: in degrees the others would leave their limits (joint 4's
    # range is [-3.07, -0.07] rad, and deg2rad(-2.356) = -0.041 is above it).
    q = panda.q0.copy()
    q[0] = 40.0
    message = _raises(
        ex.ConfigurationError,
        lambda: tq.Configuration(panda, q),
        "q[0]",
        "'panda_joint1'",
        "above its upper limit",
        "if it is in degrees",
        "joint order",
    )
    assert "looks like degrees" not in message
    assert "more joint" not in message  # only one joint is out


def test_floating_base_degrees_point_at_the_revolute_entries(talos):
    q = talos.q0.copy()
    q[7:] = np.rad2deg(q[7:])
    i, joint, _, _ = _first_far_joint(talos, q)
    assert i >= 7  # the free-flyer's entries are not revolute joints
    _raises(
        ex.ConfigurationError,
        lambda: tq.Configuration(talos, q),
        f"q[{i}]",
        repr(joint),
        "convert its revolute entries with np.deg2rad",
    )


def test_joints_without_limits_and_prismatic_joints_are_not_checked(panda):
    # Revolute joints whose model says "no limit" (inf, or Pinocchio's max double).
    for bound in (np.inf, np.finfo(float).max):
        free = tq.Robot.planar(2, q_min=-bound, q_max=bound)
        assert tq.Configuration(free, [100.0, -100.0]).q[0] == 100.0
    # A prismatic joint far outside is not a degrees mistake (metres): left alone.
    tiago = tq.Robot.from_example("tiago")
    lift = tiago.model.joints[tiago.joint_id("torso_lift_joint")]
    assert lift.shortname() == "JointModelPZ"
    q = tiago.q0.copy()
    q[lift.idx_q] = tiago.model.upperPositionLimit[lift.idx_q] + 10.0
    assert tq.Configuration(tiago, q).q[lift.idx_q] == q[lift.idx_q]


def test_posture_target_in_degrees_is_refused_at_the_first_solve(panda):
    cfg = tq.Configuration(panda)
    task = tq.PostureTask(target=np.rad2deg(panda.q0), name="rest")
    _raises(
        ex.ConfigurationError,
        lambda: tq.solve([[task]], cfg, DT, solver="daqp"),
        "PostureTask 'rest'",
        "target[1]",
        "'panda_joint2'",
        "np.deg2rad",
    )
    # Converted, the same target is the current posture: nothing to do.
    task.set_target(np.deg2rad(np.rad2deg(panda.q0)))
    v = tq.solve([[task]], cfg, DT, solver="daqp")
    assert np.max(np.abs(v)) < 1e-9


def test_costs_refuse_a_reference_in_degrees(panda):
    cfg = tq.Configuration(panda)
    q_deg = np.rad2deg(panda.q0)
    _raises(
        ex.ConfigurationError,
        lambda: tq.PostureCost(q_ref=q_deg).gradient(cfg),
        "q_ref[1]",
        "np.deg2rad",
    )
    _raises(
        ex.ConfigurationError,
        lambda: tq.JointLimitCost(q_center=q_deg).value(cfg),
        "q_center[1]",
        "np.deg2rad",
    )
    # Given in radians, both are what their formulas say at q0.
    assert tq.PostureCost(q_ref=np.deg2rad(q_deg)).value(cfg) == pytest.approx(0.0, abs=1e-20)
    centre = 0.5 * (panda.model.lowerPositionLimit + panda.model.upperPositionLimit)
    assert tq.JointLimitCost(q_center=centre).value(cfg) == pytest.approx(
        tq.JointLimitCost().value(cfg), rel=1e-12
    )


def test_ik_start_in_degrees_is_refused(panda):
    cfg = tq.Configuration(panda)
    hand = tq.FrameTask("panda_hand")
    hand.set_target_from_configuration(cfg)
    _raises(
        ex.ConfigurationError,
        lambda: ik.solve(panda, [[hand]], np.rad2deg(panda.q0)),
        "'panda_joint2'",
        "np.deg2rad",
    )


# ------------------------------------------------- 2. a Robot where a cfg goes
def test_a_robot_where_the_configuration_goes_is_refused(panda):
    stack = [[tq.PostureTask(cost=1.0)]]
    fragments = ("the Robot 'panda'", "tq.Configuration(robot, q)")
    _raises(ex.WrongTypeError, lambda: tq.solve(stack, panda, DT), *fragments)
    _raises(ex.WrongTypeError, lambda: tq.Solver(stack).solve(panda, DT), *fragments)
    _raises(ex.WrongTypeError, lambda: tq.PostureTask().compute_rows(panda, DT), *fragments)
    _raises(ex.WrongTypeError, lambda: tq.PostureCost().value(panda), *fragments)
    _raises(
        ex.WrongTypeError, lambda: tq.solve(stack, panda.model, DT), "a pin.Model", "Configuration"
    )
    # A WrongTypeError is still a TypeError for generic handlers.
    with pytest.raises(TypeError):
        tq.solve(stack, panda, DT)


def test_ik_given_a_configuration_says_how_to_pass_it(panda):
    cfg = tq.Configuration(panda)
    _raises(
        ex.WrongTypeError,
        lambda: ik.solve(cfg, [[tq.PostureTask()]]),
        "tq.ik.solve(cfg.robot, stack, q_init=cfg.q)",
    )


# ---------------------------------------------- 3. one limit, one constraint
def _far_posture(panda: tq.Robot) -> tuple[tq.Configuration, tq.PostureTask]:
    target = panda.q0.copy()
    target[0] += 1.0  # 1 rad in one 10 ms step: 100 rad/s asked, far above the limit
    return tq.Configuration(panda), tq.PostureTask(target=target)


def test_a_single_limit_is_a_one_element_list(panda):
    cfg, posture = _far_posture(panda)
    single = tq.solve([[posture]], cfg, DT, solver="daqp", limits=VelocityLimit())
    listed = tq.solve([[posture]], cfg, DT, solver="daqp", limits=[VelocityLimit()])
    free = tq.solve([[posture]], cfg, DT, solver="daqp")
    np.testing.assert_array_equal(single, listed)
    # The limit really acts: joint 1 is held at the model's velocity limit.
    v_max = panda.model.velocityLimit[0]
    assert free[0] == pytest.approx(1.0 / DT)
    assert single[0] == pytest.approx(v_max, rel=1e-9)
    assert tq.Solver([[posture]], limits=ConfigurationLimit()).limits[0].gain == 0.5


def test_a_single_constraint_is_a_one_element_list(panda):
    cfg, posture = _far_posture(panda)
    rng = np.random.default_rng(0)
    row = tq.LinearTask(rng.standard_normal((1, 7)), [0.3], name="one_row")
    single = tq.solve([[posture]], cfg, DT, solver="daqp", constraints=row)
    listed = tq.solve([[posture]], cfg, DT, solver="daqp", constraints=[row])
    np.testing.assert_array_equal(single, listed)
    np.testing.assert_allclose(row.A @ single, [0.3], atol=1e-9)  # held exactly
    assert abs(row.A @ tq.solve([[posture]], cfg, DT, solver="daqp") - 0.3)[0] > 1e-3


def test_the_testing_helpers_take_a_single_limit_and_constraint(panda):
    cfg, posture = _far_posture(panda)
    row = tq.LinearTask(np.random.default_rng(1).standard_normal((1, 7)), [0.2], name="row")
    kw = {"reference": "quadprog", "solvers": ["daqp"]}
    single = tq.testing.compare([[posture]], cfg, DT, limits=VelocityLimit(), constraints=row, **kw)
    listed = tq.testing.compare(
        [[posture]], cfg, DT, limits=[VelocityLimit()], constraints=[row], **kw
    )
    for one, many in zip(single.runs, listed.runs, strict=True):
        np.testing.assert_array_equal(one.v, many.v)
        np.testing.assert_allclose(row.A @ one.v, [0.2], atol=1e-9)  # the constraint held
        assert one.v[0] == pytest.approx(panda.model.velocityLimit[0], rel=1e-9)  # the limit
    assert single.runs and all(run.agrees for run in single.runs)


def test_what_is_not_a_limit_is_still_named(panda):
    stack = [[tq.PostureTask()]]
    cfg = tq.Configuration(panda)
    _raises(
        ex.LimitError,
        lambda: tq.solve(stack, cfg, DT, limits=VelocityLimit),
        "limits[0] is the class VelocityLimit",
        "VelocityLimit(...)",
    )
    _raises(ex.LimitError, lambda: tq.solve(stack, cfg, DT, limits="velocity"), "'velocity'")
    _raises(ex.StackError, lambda: tq.solve(stack, cfg, DT, constraints="hand"), "'hand'")


def test_ik_takes_a_single_limit_and_constraint(panda):
    cfg = tq.Configuration(panda)
    hand = tq.FrameTask("panda_hand", orientation_cost=0.0, name="hand")
    hand.set_target_from_configuration(cfg)
    target = hand.target.copy()
    target.translation = target.translation + np.array([0.05, 0.0, 0.0])
    hand.set_target(target)
    held = tq.FrameTask("panda_link7", position_cost=0.0, orientation_cost=0.0, name="noop")
    held.set_target_from_configuration(cfg)
    result = ik.solve(
        panda, [[hand]], seed=0, limits=ConfigurationLimit(gain=0.9), constraints=held
    )
    assert result.success, result
    reached = tq.Configuration(panda, result.q).get_transform_frame_to_world("panda_hand")
    np.testing.assert_allclose(reached.translation, target.translation, atol=1e-3)


# ------------------------------------------------------ 4. Pink's spellings
def test_pink_configuration_signature(panda):
    model, data = panda.model, panda.model.createData()
    _raises(
        ex.WrongTypeError,
        lambda: tq.Configuration(model, data, panda.q0),
        "(model, data, q)",
        "tq.Configuration(model, q)",
    )
    _raises(ex.WrongTypeError, lambda: tq.Configuration(model, data), "tq.Configuration(model, q)")
    np.testing.assert_array_equal(tq.Configuration(model, panda.q0).q, panda.q0)


def test_pink_configuration_limit_signature(panda):
    _raises(
        ex.LimitError,
        lambda: ConfigurationLimit(panda.model, config_limit_gain=0.5),
        "config_limit_gain",
        "no model",
        "ConfigurationLimit(gain=0.5)",
    )
    _raises(
        ex.LimitError,
        lambda: ConfigurationLimit(config_limit_gain=0.25),
        "ConfigurationLimit(gain=0.25)",
    )
    _raises(ex.LimitError, lambda: ConfigurationLimit(gian=0.5), "'gian'", "did you mean 'gain'?")


@pytest.mark.parametrize(
    ("make", "pink_name", "setter"),
    [
        (lambda: tq.FrameTask("panda_hand"), "transform_target_to_world", "set_target(pose)"),
        (
            lambda: tq.RelativeFrameTask("panda_hand", "panda_link0"),
            "transform_target_to_root",
            "set_target(pose)",
        ),
        (lambda: tq.PostureTask(), "target_q", "set_target(q)"),
        (lambda: tq.ComTask(), "target_com", "set_target(position)"),
    ],
)
def test_pink_attribute_names_say_the_taskqp_name(make, pink_name, setter):
    task = make()
    fragments = (repr(pink_name), "Pink's name", "task.target", f"task.{setter}")
    _raises(ex.WrongAttributeError, lambda: getattr(task, pink_name), *fragments)
    assert not hasattr(task, pink_name)  # an AttributeError, as hasattr expects

    def write() -> None:
        setattr(task, pink_name, object())

    _raises(ex.WrongAttributeError, write, *fragments)
    assert task.target is None  # the write did not make a stray attribute either
    assert pink_name not in vars(task)


def test_a_frame_task_still_copies_and_pickles(panda):
    # ik.solve_batch sends tasks to workers by pickle; the Pink names must not get in the way.
    task = tq.FrameTask("panda_hand", name="hand")
    task.set_target_from_configuration(tq.Configuration(panda))
    for clone in (copy.deepcopy(task), pickle.loads(pickle.dumps(task))):
        assert clone.target.isApprox(task.target)
        assert clone.name == "hand"


def test_pink_argument_order_of_solve(panda):
    cfg = tq.Configuration(panda)
    stack = [[tq.PostureTask()]]
    _raises(
        ex.WrongTypeError,
        lambda: tq.solve(cfg, stack, DT),
        "stack first",
        "solve_ik(configuration, tasks, dt)",
        "tq.solve(stack, configuration, dt)",
    )
    _raises(ex.WrongTypeError, lambda: tq.Solver(cfg), "tq.Solver(stack, ...)")
    _raises(
        ex.WrongTypeError,
        lambda: tq.solve(tq.JointSpaceConfiguration(np.zeros(3)), stack, DT),
        "tq.solve(stack, configuration, dt)",
    )


# -------------------------------------------------------------- 5. messages
def test_unknown_backend_names_suggest_the_nearest(panda):
    stack = [[tq.PostureTask()]]
    _raises(
        ex.UnknownSolverError,
        lambda: tq.Solver(stack, solver="daqpp"),
        "'daqpp'",
        "did you mean 'daqp'",
        "installed:",
    )
    _raises(
        ex.UnknownSolverError,
        lambda: tq.Solver(stack, solver="qpsolvers:quadprg"),
        "did you mean 'quadprog'",
    )
    _raises(ex.UnknownSolverError, lambda: tq.Solver(stack, solver="OSQPP"), "'osqp'")
    # A known solver that is not installed is not suggested to itself, and a
    # name like no other gets no guess.
    for name in ("gurobi", "zzzzzz"):
        message = _raises(ex.UnknownSolverError, lambda n=name: tq.Solver(stack, solver=n))
        assert "did you mean" not in message, message


def _same_name_contacts(panda: tq.Robot) -> tuple[tq.Configuration, list[tq.FrameTask]]:
    cfg = tq.Configuration(panda)
    held, slid = tq.FrameTask("panda_hand"), tq.FrameTask("panda_hand")
    held.set_target_from_configuration(cfg)
    pose = held.target.copy()
    pose.translation = pose.translation + np.array([0.01, 0.0, 0.0])
    slid.set_target(pose)
    assert held.name == slid.name == "frame:panda_hand"  # the reported case: default names
    return cfg, [held, slid]


@pytest.mark.parametrize("solver", [None, "daqp"])
def test_conflicting_constraints_of_the_same_name_are_told_apart(panda, solver):
    cfg, contacts = _same_name_contacts(panda)
    with pytest.raises(ex.InfeasibleError) as info:
        tq.solve([[tq.PostureTask()]], cfg, DT, solver=solver, constraints=contacts)
    pair = "frame:panda_hand (constraints[0]) vs frame:panda_hand (constraints[1])"
    assert pair in str(info.value)
    assert info.value.conflicting == [pair]


def test_weighted_infeasible_message_tells_same_names_apart(panda):
    cfg, contacts = _same_name_contacts(panda)
    with pytest.raises(ex.InfeasibleError) as info:
        tq.solve(
            [[tq.PostureTask()]], cfg, DT, method="weighted", solver="osqp", constraints=contacts
        )
    message = str(info.value)
    assert "frame:panda_hand (constraints[0]), frame:panda_hand (constraints[1])" in message


def test_a_folder_given_as_urdf_lists_the_urdf_files_it_holds(tmp_path):
    source = example_robot_data_dir() / "ur_description" / "urdf" / "ur5_robot.urdf"
    (tmp_path / "urdf").mkdir()
    shutil.copy(source, tmp_path / "urdf" / "ur5_robot.urdf")
    (tmp_path / "urdf" / "notes.txt").write_text("not a robot")
    message = _raises(
        ex.RobotNotFoundError,
        lambda: tq.Robot.from_urdf(tmp_path),
        "is a directory, not a URDF file",
        "urdf/ur5_robot.urdf",
    )
    assert "does not exist" not in message and "notes.txt" not in message
    # The file the message points at loads (the UR5: six revolute joints).
    assert tq.Robot.from_urdf(tmp_path / "urdf" / "ur5_robot.urdf").nq == 6
    empty = tmp_path / "empty"
    empty.mkdir()
    _raises(ex.RobotNotFoundError, lambda: tq.Robot.from_urdf(empty), "holds no .urdf file")
    _raises(
        ex.RobotNotFoundError, lambda: tq.Robot.from_urdf(tmp_path / "nope.urdf"), "does not exist"
    )
