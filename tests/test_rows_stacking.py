"""A level's rows in the layout: one finiteness check per level still names the culprit; costs.

The stacked block (:meth:`ProblemLayout.level`, each task's own rows, as the
Python formulations read them) is compared with the per-task definition
``diag(c) A`` / ``c ∘ b`` built from each task's own (checked) ``compute_rows``.
"""

from __future__ import annotations

import numpy as np
import pytest

import taskqp as tq
from taskqp.exceptions import NonFiniteError
from taskqp.problem import ProblemLayout
from taskqp.stack import Level, Stack
from taskqp.tasks.task import Task


class _NanTask(Task):
    """A task whose Jacobian holds NaN (a broken user task)."""

    def compute_error(self, configuration):
        return np.zeros(2)

    def compute_jacobian(self, configuration):
        J = np.ones((2, configuration.nv))
        J[1, 0] = np.nan
        return J


def _level(*tasks) -> Level:
    return Stack([list(tasks)]).levels[0]


def _laid_out(level: Level, cfg, dt: float = 0.01) -> ProblemLayout:
    """One level laid out with every task writing its own rows, and filled at ``cfg``."""
    layout = ProblemLayout([level], [], [], cfg, dt, kernel_rows=False)
    layout.fill(cfg, dt)
    return layout


def test_stacked_rows_equal_the_per_task_definition() -> None:
    robot = tq.Robot.planar(n_links=5)
    cfg = tq.Configuration(robot, np.linspace(0.2, -0.4, 5))
    frame = tq.FrameTask("end_effector", position_cost=[1.0, 2.0, 0.5], orientation_cost=0.3)
    frame.set_target_from_configuration(tq.Configuration(robot, np.zeros(5)))
    posture = tq.PostureTask(cost=0.2, gain=0.5)
    linear = tq.LinearTask(np.arange(10.0).reshape(2, 5), np.array([1.0, -1.0]), cost=3.0)
    level = _level(frame, posture, linear)
    view = _laid_out(level, cfg).level(0)
    A, b = view.weighted
    ref = [t.compute_rows(cfg, 0.01) for t in (frame, posture, linear)]
    np.testing.assert_array_equal(A, np.vstack([r.A * r.cost[:, None] for r in ref]))
    np.testing.assert_array_equal(b, np.concatenate([r.b * r.cost for r in ref]))
    assert view.equality_names == [r.name for r in ref for _ in range(r.b.size)]


def test_nan_rows_name_the_task_in_a_stacked_level() -> None:
    cfg = tq.Configuration(tq.Robot.planar(n_links=3))
    level = _level(tq.PostureTask(), _NanTask(name="broken"), tq.DampingTask())
    with pytest.raises(NonFiniteError, match="'broken' produced NaN or inf rows"):
        _laid_out(level, cfg)
    with pytest.raises(NonFiniteError, match="'broken'"):
        _NanTask(name="broken").compute_rows(cfg, 0.01)  # the task's own check is kept


def test_cost_changes_reach_the_rows() -> None:
    cfg = tq.Configuration(tq.Robot.planar(n_links=3), np.array([0.3, 0.2, 0.1]))
    posture = tq.PostureTask(cost=1.0)
    np.testing.assert_array_equal(posture.compute_rows(cfg, 0.01).cost, np.ones(3))
    posture.set_cost(2.0)
    np.testing.assert_array_equal(posture.compute_rows(cfg, 0.01).cost, np.full(3, 2.0))
    posture.set_cost(np.array([1.0, 2.0, 3.0]))
    np.testing.assert_array_equal(posture.compute_rows(cfg, 0.01).cost, [1.0, 2.0, 3.0])
    frame = tq.FrameTask("end_effector", position_cost=1.0, orientation_cost=1.0)
    frame.set_target_from_configuration(cfg)
    frame.set_orientation_cost(0.0)
    np.testing.assert_array_equal(frame.compute_rows(cfg, 0.01).cost, [1, 1, 1, 0, 0, 0])


def test_rows_of_cost_zero_are_left_out_and_the_objective_is_unchanged() -> None:
    robot = tq.Robot.planar(n_links=5)
    cfg = tq.Configuration(robot, np.linspace(0.2, -0.4, 5))
    frame = tq.FrameTask("end_effector", position_cost=[1.0, 0.0, 2.0], orientation_cost=0.0)
    frame.set_target_from_configuration(tq.Configuration(robot, np.zeros(5)))
    posture = tq.PostureTask(cost=np.array([0.5, 0.0, 1.0, 0.0, 2.0]))
    level = _level(frame, posture)
    layout = _laid_out(level, cfg)
    A, b = layout.level(0).weighted
    ref = [t.compute_rows(cfg, 0.01) for t in (frame, posture)]
    A_all = np.vstack([r.A * r.cost[:, None] for r in ref])
    b_all = np.concatenate([r.b * r.cost for r in ref])
    assert A.shape[0] == 2 + 3  # frame x, z; posture joints 0, 2, 4
    np.testing.assert_allclose(A.T @ A, A_all.T @ A_all, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(A.T @ b, A_all.T @ b_all, rtol=1e-14, atol=1e-14)
    # A cost set afresh is seen by the next fill (the row selection is not stale).
    frame.set_orientation_cost(1.0)
    posture.set_cost(1.0)
    layout.fill(cfg, 0.01)
    assert layout.level(0).weighted[0].shape[0] == 5 + 5  # frame y still off


def test_a_task_cost_is_changed_through_its_setter_not_in_place() -> None:
    posture = tq.PostureTask(cost=np.array([1.0, 2.0, 3.0]))
    with pytest.raises(ValueError, match="read-only"):
        posture.cost[0] = 0.0
    posture.set_cost(np.array([0.0, 2.0, 3.0]))
    np.testing.assert_array_equal(posture.cost, [0.0, 2.0, 3.0])


@pytest.mark.parametrize("kind", ["frame", "com", "posture"])
def test_rows_are_the_task_error_and_jacobian(kind) -> None:
    """The one-pass rows (``compute_error_and_jacobian``) equal the two separate methods."""
    robot = tq.Robot.from_example("panda")
    rng = np.random.default_rng(3)
    q = robot.q0 + 0.3 * rng.standard_normal(robot.nq)
    cfg = tq.Configuration(robot, q)
    if kind == "frame":
        task = tq.FrameTask("panda_hand", position_cost=1.0, orientation_cost=0.5, gain=0.7)
        task.set_target_from_configuration(tq.Configuration(robot))
        task.set_feedforward(rng.standard_normal(6))
    elif kind == "com":
        task = tq.ComTask(gain=0.4)
        task.set_target(np.array([0.1, 0.0, 0.5]))
    else:
        task = tq.PostureTask(gain=0.3)
    dt = 0.005
    rows = task.compute_rows(cfg, dt)
    ff = task.compute_feedforward(cfg)
    b = -(task.gain / dt) * task.compute_error(cfg) + (0.0 if ff is None else ff)
    np.testing.assert_allclose(rows.A, task.compute_jacobian(cfg), rtol=0, atol=1e-14)
    np.testing.assert_allclose(rows.b, b, rtol=1e-14, atol=1e-14)
    assert np.abs(rows.b).max() > 1e-3  # a real error, not a trivial zero
