"""Every row of the "coming from Pink" guide's table, checked against both libraries' code.

The table is read from ``docs/guides/coming_from_pink.rst``; each row has a
check below (keyed by the row's first Pink literal), and a row without one,
or a check without its row, fails ``test_every_row_is_checked``. Signatures
are compared by inspection: the parameters a cell writes must be the first
parameters of the real signature, in that order, with the defaults it states.
"""

from __future__ import annotations

import ast
import inspect
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

import taskqp as tq
from taskqp.formulations.weighted import DEFAULT_DAMPING

pink = pytest.importorskip("pink")
from pink import limits as pink_limits  # noqa: E402
from pink import tasks as pink_tasks  # noqa: E402

GUIDE = Path(__file__).resolve().parents[1] / "docs" / "guides" / "coming_from_pink.rst"
_UNSTATED = object()


def table_rows() -> list[tuple[str, str]]:
    """``(pink cell, taskqp cell)`` of each body row, whitespace collapsed."""
    text = GUIDE.read_text()
    body = text[text.index(".. list-table::") :]
    body = body[: body.index("\nConventions")]
    rows: list[list[str]] = []
    for line in body.splitlines():
        if line.startswith("   * - "):
            rows.append([line[7:]])
        elif line.startswith("     - "):
            rows[-1].append(line[7:])
        elif line.startswith("       ") and rows:
            rows[-1][-1] += " " + line.strip()
    cells = [(" ".join(r[0].split()), " ".join(r[1].split())) for r in rows]
    assert cells[0] == ("Pink", "taskqp"), cells[0]
    return cells[1:]


def literals(cell: str) -> list[str]:
    return re.findall(r"``(.+?)``", cell)


def stated(code: str) -> tuple[list[str], dict[str, Any]]:
    """Parameter names a call writes (positional, then keywords) and the defaults it states."""
    call = ast.parse(code, mode="eval").body
    assert isinstance(call, ast.Call), code
    names = [a.id for a in call.args if isinstance(a, ast.Name)]
    defaults: dict[str, Any] = {}
    for kw in call.keywords:
        names.append(str(kw.arg))
        if isinstance(kw.value, ast.Constant):
            defaults[str(kw.arg)] = kw.value.value
    return names, defaults


def parameters(obj: Any) -> list[inspect.Parameter]:
    params = list(inspect.signature(obj).parameters.values())
    return [p for p in params if p.name != "self" and p.kind is not p.VAR_KEYWORD]


def assert_signature(obj: Any, code: str) -> None:
    """``code`` writes the leading parameters of ``obj``, in order, with their real defaults."""
    names, defaults = stated(code)
    real = parameters(obj)
    assert [p.name for p in real[: len(names)]] == names, (code, [p.name for p in real])
    for p in real[: len(names)]:
        if p.name in defaults:
            assert p.default == defaults[p.name], (code, p.name, p.default)


def assert_call(obj: Any, code: str) -> None:
    """Each keyword ``code`` passes exists in ``obj``'s signature (a call, not a signature)."""
    call = ast.parse(code, mode="eval").body
    assert isinstance(call, ast.Call), code
    real = {p.name for p in parameters(obj)}
    for kw in call.keywords:
        assert kw.arg in real, (code, kw.arg)
    positional = [p for p in parameters(obj) if p.default is p.empty]
    assert len(call.args) <= max(len(positional), 1), code


@pytest.fixture(scope="module")
def panda() -> tq.Robot:
    return tq.Robot.from_example("panda")


def _pink_cfg(robot: tq.Robot) -> Any:
    return pink.Configuration(robot.model, robot.model.createData(), robot.q0)


# ---------------------------------------------------------------- the checks
def check_configuration(p: str, t: str, robot: tq.Robot) -> None:
    assert_signature(pink.Configuration, literals(p)[0].removeprefix("pink."))
    assert_signature(tq.Configuration, literals(t)[0].removeprefix("tq."))
    np.testing.assert_array_equal(tq.Configuration(robot).q, robot.q0)  # q defaults to q0
    np.testing.assert_array_equal(tq.Configuration(robot.model).q.shape, robot.q0.shape)


def check_integrate_inplace(p: str, t: str, robot: tq.Robot) -> None:
    assert_signature(pink.Configuration.integrate_inplace, literals(p)[0].split(".", 1)[1])
    assert_signature(tq.Configuration.integrate_inplace, literals(t)[0].split(".", 1)[1])


def check_integrate(p: str, t: str, robot: tq.Robot) -> None:
    assert_signature(pink.Configuration.integrate, literals(p)[0].split(".", 1)[1])
    assert_signature(tq.Configuration.integrate, literals(t)[0].split(".", 1)[1])
    cfg, v = tq.Configuration(robot), np.full(robot.nv, 0.1)
    q_new = cfg.integrate(v, 0.01)
    np.testing.assert_allclose(q_new, pin.integrate(robot.model, robot.q0, 0.01 * v))
    np.testing.assert_array_equal(cfg.q, robot.q0)  # cfg unchanged


def check_update(p: str, t: str, robot: tq.Robot) -> None:
    assert_signature(pink.Configuration.update, "update(q)")
    assert_signature(tq.Configuration.update, literals(t)[0].split(".", 1)[1])
    cfg = tq.Configuration(robot)
    q = pin.integrate(robot.model, robot.q0, np.full(robot.nv, 0.01))
    cfg.update(q)
    np.testing.assert_array_equal(cfg.q, q)
    copy = cfg.q
    if copy.flags.writeable:  # "a read-only copy": writing to it cannot change cfg
        copy[0] += 1.0
    np.testing.assert_array_equal(cfg.q, q)


def check_get_transform(p: str, t: str, robot: tq.Robot) -> None:
    assert_signature(pink.Configuration.get_transform_frame_to_world, "f(frame)")
    assert_signature(tq.Configuration.get_transform_frame_to_world, "f(frame)")
    pose_pink = _pink_cfg(robot).get_transform_frame_to_world("panda_hand")
    pose_tq = tq.Configuration(robot).get_transform_frame_to_world("panda_hand")
    assert pose_pink.isApprox(pose_tq, 1e-12)


def check_frame_task(p: str, t: str, robot: tq.Robot) -> None:
    assert_signature(pink_tasks.FrameTask, literals(p)[0])
    tq_signature, tq_example = literals(t)[0], literals(t)[1]
    assert "target" in stated(tq_signature.removeprefix("tq."))[0]  # the positional target
    assert_signature(tq.FrameTask, tq_signature.removeprefix("tq."))
    assert_call(tq.FrameTask, tq_example.removeprefix("tq."))
    # the second positional argument really is the target pose
    pose = tq.Configuration(robot).get_transform_frame_to_world("panda_hand")
    assert tq.FrameTask("panda_hand", pose).target.isApprox(pose)


def check_relative_get_transform(p: str, t: str, robot: tq.Robot) -> None:
    assert_signature(pink.Configuration.get_transform, literals(p)[0].split(".", 1)[1])
    assert_signature(tq.Configuration.get_transform, literals(t)[0].split(".", 1)[1])
    pose_pink = _pink_cfg(robot).get_transform("panda_hand", "panda_link3")
    pose_tq = tq.Configuration(robot).get_transform("panda_hand", "panda_link3")
    assert pose_pink.isApprox(pose_tq, 1e-12)


def check_relative_frame_task(p: str, t: str, robot: tq.Robot) -> None:
    assert_signature(pink_tasks.RelativeFrameTask, literals(p)[0])
    assert_signature(tq.RelativeFrameTask, literals(t)[0].removeprefix("tq."))
    assert "lm_damping" in {q.name for q in parameters(tq.RelativeFrameTask)}
    with pytest.raises(tq.exceptions.WrongTypeError):  # Pink's positional costs
        tq.RelativeFrameTask("panda_hand", "panda_link3", 1.0, 1.0)


def check_joint_coupling_task(p: str, t: str, robot: tq.Robot) -> None:
    assert_signature(pink_tasks.JointCouplingTask, literals(p)[0])
    assert_signature(tq.JointCouplingTask, literals(t)[0].removeprefix("tq."))
    with pytest.raises(tq.exceptions.WrongTypeError):  # Pink's positional cost
        tq.JointCouplingTask(["panda_joint1", "panda_joint3"], [1.0, -1.0], 1.0)


def check_collision_barriers(p: str, t: str, robot: tq.Robot) -> None:
    from pink import barriers

    for name in literals(p):
        assert issubclass(getattr(barriers, name), barriers.Barrier)
    assert_call(tq.CollisionAvoidanceTask, literals(t)[0].removeprefix("tq.").replace("...", ""))
    assert issubclass(tq.CollisionAvoidanceTask, tq.InequalityTask)


def check_posture_task(p: str, t: str, robot: tq.Robot) -> None:
    assert_signature(pink_tasks.PostureTask, literals(p)[0])
    assert_signature(tq.PostureTask, literals(t)[0].removeprefix("tq."))
    # the target defaults to the robot's reference posture: no error there
    task = tq.PostureTask(cost=1.0)
    assert np.linalg.norm(task.compute_error(tq.Configuration(robot))) == 0.0


def check_com_task(p: str, t: str, robot: tq.Robot) -> None:
    assert_signature(pink_tasks.ComTask, literals(p)[0])
    assert_signature(tq.ComTask, literals(t)[0].removeprefix("tq."))


def check_damping_task(p: str, t: str, robot: tq.Robot) -> None:
    assert_signature(pink_tasks.DampingTask, literals(p)[0])
    assert_signature(tq.DampingTask, literals(t)[0].removeprefix("tq."))


def check_set_target(p: str, t: str, robot: tq.Robot) -> None:
    cfg = tq.Configuration(robot)
    pose = cfg.get_transform_frame_to_world("panda_hand")
    for pink_task in (pink_tasks.FrameTask("panda_hand", 1.0, 1.0), pink_tasks.ComTask(1.0)):
        assert len(parameters(pink_task.set_target)) == 1  # one target (Pink names it per task)
    frame, com, posture = tq.FrameTask("panda_hand"), tq.ComTask(), tq.PostureTask()
    for task in (frame, com, posture):
        assert_signature(task.set_target, "set_target(target)")
    frame.set_target(pose)  # a pin.SE3
    com.set_target(np.array([0.1, 0.0, 0.5]))  # a 3-vector (m)
    posture.set_target(robot.q0)  # a q
    np.testing.assert_array_equal(com.target, [0.1, 0.0, 0.5])


def check_set_target_from_configuration(p: str, t: str, robot: tq.Robot) -> None:
    for task in (pink_tasks.FrameTask("panda_hand", 1.0, 1.0), pink_tasks.PostureTask(1.0)):
        assert_signature(task.set_target_from_configuration, "f(configuration)")
    cfg = tq.Configuration(robot)
    for task in (tq.FrameTask("panda_hand"), tq.ComTask(), tq.PostureTask()):
        task.set_target_from_configuration(cfg)
        assert np.linalg.norm(task.compute_error(cfg)) < 1e-12


def check_target_attribute(p: str, t: str, robot: tq.Robot) -> None:
    assert literals(p)[0] == "frame_task.transform_target_to_world"
    assert literals(t)[0] == "frame_task.target"
    pose = tq.Configuration(robot).get_transform_frame_to_world("panda_hand")
    pink_task, tq_task = pink_tasks.FrameTask("panda_hand", 1.0, 1.0), tq.FrameTask("panda_hand")
    pink_task.set_target(pose)
    tq_task.set_target(pose)
    assert pink_task.transform_target_to_world.isApprox(tq_task.target, 1e-12)


def check_solve(p: str, t: str, robot: tq.Robot) -> None:
    assert_call(pink.solve_ik, literals(p)[0])
    assert_call(tq.solve, literals(t)[0].removeprefix("tq."))


def check_damping(p: str, t: str, robot: tq.Robot) -> None:
    assert inspect.signature(pink.solve_ik).parameters["damping"].default == 1e-12
    assert_call(tq.solve, literals(t)[0].removeprefix("tq."))
    assert "10^{-9}" in t and DEFAULT_DAMPING == 1e-9


def check_limits_default(p: str, t: str, robot: tq.Robot) -> None:
    assert inspect.signature(pink.solve_ik).parameters["limits"].default is None
    assert inspect.signature(tq.solve).parameters["limits"].default is None
    # no limit unless asked: a task asking for 10 rad/s gets it
    cfg = tq.Configuration(robot)
    v_max = robot.model.velocityLimit
    fast = tq.LinearTask(np.eye(robot.nv), 10.0 * v_max)
    v = tq.solve(tq.Stack([[fast]]), cfg, 0.01, method="weighted")
    assert np.all(np.abs(v) > v_max)
    assert literals(t)[0] == "limits=[tq.ConfigurationLimit(), tq.VelocityLimit()]"


def check_configuration_limit(p: str, t: str, robot: tq.Robot) -> None:
    assert_signature(pink_limits.ConfigurationLimit, literals(p)[0])
    assert_signature(tq.ConfigurationLimit, literals(t)[0].removeprefix("tq."))


def check_velocity_limit(p: str, t: str, robot: tq.Robot) -> None:
    assert_signature(pink_limits.VelocityLimit, literals(p)[0])
    assert_signature(tq.VelocityLimit, literals(t)[0].removeprefix("tq."))


def check_constraints(p: str, t: str, robot: tq.Robot) -> None:
    assert_call(pink.solve_ik, literals(p)[0])
    assert_call(tq.solve, literals(t)[0].removeprefix("tq."))


def check_exceptions(p: str, t: str, robot: tq.Robot) -> None:
    assert issubclass(pink.exceptions.NoSolutionFound, Exception)
    for name in ("SolverError", "InfeasibleError"):
        assert f"taskqp.exceptions.{name}" in t
        assert issubclass(getattr(tq.exceptions, name), tq.exceptions.TaskqpError)


CHECKS: dict[str, Callable[[str, str, tq.Robot], None]] = {
    "pink.Configuration(model, data, q)": check_configuration,
    "configuration.integrate_inplace(velocity, dt)": check_integrate_inplace,
    "configuration.integrate(velocity, dt)": check_integrate,
    "configuration.update(q)": check_update,
    "configuration.get_transform_frame_to_world(frame)": check_get_transform,
    "FrameTask(frame, position_cost, orientation_cost, lm_damping=0.0, gain=1.0)": (
        check_frame_task
    ),
    "configuration.get_transform(source, dest)": check_relative_get_transform,
    "RelativeFrameTask(frame, root, position_cost, orientation_cost, lm_damping, gain)": (
        check_relative_frame_task
    ),
    "JointCouplingTask(joint_names, ratios, cost, configuration)": check_joint_coupling_task,
    "SelfCollisionBarrier": check_collision_barriers,
    "PostureTask(cost, lm_damping=0.0, gain=1.0)": check_posture_task,
    "ComTask(cost, lm_damping=0.0, gain=1.0)": check_com_task,
    "DampingTask(cost)": check_damping_task,
    "task.set_target(target)": check_set_target,
    "task.set_target_from_configuration(configuration)": check_set_target_from_configuration,
    "frame_task.transform_target_to_world": check_target_attribute,
    'solve_ik(configuration, tasks, dt, solver="daqp")': check_solve,
    "solve_ik(..., damping=1e-12)": check_damping,
    "solve_ik(..., limits=None)": check_limits_default,
    "ConfigurationLimit(model, config_limit_gain=0.5)": check_configuration_limit,
    "VelocityLimit(model, velocity_limit=None)": check_velocity_limit,
    "solve_ik(..., constraints=[task])": check_constraints,
    "pink.exceptions.NoSolutionFound": check_exceptions,
}


def _key(pink_cell: str) -> str:
    return literals(pink_cell)[0]


def test_every_row_is_checked() -> None:
    keys = [_key(p) for p, _ in table_rows()]
    assert len(keys) == len(set(keys))
    assert set(keys) == set(CHECKS), set(keys) ^ set(CHECKS)


@pytest.mark.parametrize("row", table_rows(), ids=lambda row: _key(row[0]) if row else "")
def test_row(row: tuple[str, str], panda: tq.Robot) -> None:
    pink_cell, taskqp_cell = row
    CHECKS[_key(pink_cell)](pink_cell, taskqp_cell, panda)


def test_the_checker_catches_a_missing_parameter() -> None:
    """The guide's old FrameTask row (no target) would fail the signature check."""
    with pytest.raises(AssertionError):
        assert_signature(tq.FrameTask, "FrameTask(frame, position_cost=1.0, orientation_cost=1.0)")
    with pytest.raises(AssertionError):  # a wrong default is caught too
        assert_signature(tq.ConfigurationLimit, "ConfigurationLimit(gain=0.4)")
