"""What a scenario run measures per task type, and the options a method does not use."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import taskqp as tq
from taskqp.exceptions import UnsupportedError
from taskqp.scenario import UnusedOptionsWarning, run_scenario, task_measurements

DT = 0.01


class _Pull(tq.Task):
    """``e = q − q*`` on every joint of the planar arm (rad): a task of a user's own."""

    def __init__(self, target: np.ndarray) -> None:
        super().__init__(gain=0.2, name="pull")
        self.target = target

    def compute_error_and_jacobian(self, configuration):
        return configuration.q - self.target, np.eye(configuration.nv)


class _Farthest(_Pull):
    """The same task, with a measurement of its own registered below."""


@task_measurements.register
def _(task: _Farthest, dt: float):
    return [("farthest joint", "rad", lambda c, v: float(np.max(np.abs(c.q - task.target))))]


def _scenario(task: tq.Task, **options) -> tq.Scenario:
    robot = tq.Robot.planar(n_links=3, link_length=0.5)
    return tq.Scenario(
        name="pull",
        robot=robot,
        levels=[[task]],
        dt=DT,
        steps=20,
        q_init=np.array([0.4, -0.3, 0.2]),
        methods=("lexicographic", "nullspace"),
        options=options,
    )


def test_a_task_of_ones_own_reports_its_error_norm_by_default() -> None:
    target = np.array([0.1, 0.2, -0.1])
    result = run_scenario(_scenario(_Pull(target)), "lexicographic")
    assert [c.quantity for c in result.channels] == ["error"]
    expected = np.linalg.norm(result.q[1:] - target, axis=1)  # measured after each step
    np.testing.assert_allclose(result.errors[:, 0], expected, atol=1e-12)


def test_a_registered_measurement_replaces_the_default_for_its_class_only() -> None:
    target = np.array([0.1, 0.2, -0.1])
    result = run_scenario(_scenario(_Farthest(target)), "lexicographic")
    assert [c.quantity for c in result.channels] == ["farthest joint"]
    expected = np.max(np.abs(result.q[1:] - target), axis=1)
    np.testing.assert_allclose(result.errors[:, 0], expected, atol=1e-12)
    assert task_measurements(_Pull(target), DT)[0][0] == "error"  # the parent keeps its own


def test_closed_form_names_the_options_it_does_not_use() -> None:
    scenario = _scenario(_Pull(np.zeros(3)), damping=1e-3, fast_path=False)
    with pytest.warns(UnusedOptionsWarning, match="fast_path"):
        solver = scenario.make_solver("nullspace")
    assert solver.damping == 1e-3  # what it does use is passed on
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # nothing to warn about for a QP method
        assert scenario.make_solver("lexicographic").options == {"fast_path": False}


def test_qp_method_refuses_an_option_it_does_not_take() -> None:
    with pytest.raises(UnsupportedError, match="no_such_option"):
        _scenario(_Pull(np.zeros(3)), no_such_option=1).make_solver("lexicographic")
