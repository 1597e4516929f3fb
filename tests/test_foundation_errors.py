"""Bad input to the foundation gives a specific taskqp error whose message names the culprit."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import taskqp as tq
from taskqp import exceptions as ex
from taskqp.limits.limit import Limit
from taskqp.tasks.task import InequalityRows, InequalityTask


class _Box(Limit):
    name = "box"

    def compute_bounds(self, configuration, dt):
        return -np.ones(configuration.nv), np.ones(configuration.nv)


class _Below(InequalityTask):
    """``A v <= 1``: a minimal inequality task."""

    def __init__(self, A):
        super().__init__(1.0, "below")
        self.A = A

    def compute_inequality(self, configuration, dt):
        m = self.A.shape[0]
        return InequalityRows(self.A, np.full(m, -np.inf), np.ones(m), np.ones(m))


def _raises(exc, *fragments):
    """Context manager: raises ``exc`` (a TaskqpError) with every fragment in its message."""

    class _Check:
        def __enter__(self):
            self._ctx = pytest.raises(exc)
            self._info = self._ctx.__enter__()
            return self._info

        def __exit__(self, *args):
            handled = self._ctx.__exit__(*args)
            assert isinstance(self._info.value, ex.TaskqpError)
            for fragment in fragments:
                assert fragment in str(self._info.value), (fragment, str(self._info.value))
            return handled

    return _Check()


# ---------------------------------------------------------- configurations
def test_wrong_q_size(panda):
    with _raises(ex.ConfigurationError, "7", "panda"):
        tq.Configuration(panda, np.zeros(6))
    cfg = tq.Configuration(panda)
    with _raises(ex.ConfigurationError, "7"):
        cfg.update(np.zeros(8))


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_q(panda, bad):
    q = panda.q0.copy()
    q[3] = bad
    with _raises(ex.ConfigurationError, "[3]"):
        tq.Configuration(panda, q)
    with _raises(ex.NonFiniteError, "q"):
        tq.solve(tq.Stack([[tq.LinearTask(np.eye(2), np.ones(2))]]), [0.0, bad], 0.01, "nullspace")


def test_non_unit_quaternion_on_talos(talos):
    q = talos.q0.copy()
    q[3:7] = [0.0, 0.0, 0.0, 2.0]
    with _raises(ex.ConfigurationError, "quaternion", "root_joint", "normalise"):
        tq.Configuration(talos, q)
    q[3:7] = [0.0, 0.0, 0.0, 1.0]
    tq.Configuration(talos, q)  # unit norm is fine


def test_unknown_frame_lists_near_names(panda):
    cfg = tq.Configuration(panda)
    with _raises(ex.FrameNotFoundError, "panda_hnad", "panda_hand"):
        cfg.frame_id("panda_hnad")
    task = tq.FrameTask("panda_hnad", pin.SE3.Identity())
    with _raises(ex.FrameNotFoundError, "panda_hand"):
        tq.solve(tq.Stack([[task]]), cfg, 0.01, method="nullspace")
    with _raises(ex.FrameNotFoundError, "panda_hand"):
        tq.ManipulabilityCost("panda_hnad").gradient(cfg)


def test_frame_on_plain_joint_vector():
    cfg = tq.JointSpaceConfiguration(np.zeros(3))
    with _raises(ex.UnsupportedError, "end_effector", "Configuration(robot"):
        tq.ManipulabilityCost("end_effector").gradient(cfg)


# ------------------------------------------------------------------ dt
@pytest.mark.parametrize("dt", [0.0, -0.01, np.nan, np.inf])
def test_non_positive_dt(planar, dt):
    stack = tq.Stack([[tq.DampingTask()]])
    with _raises(ex.InvalidInputError, "dt"):
        tq.solve(stack, tq.Configuration(planar), dt, method="nullspace")
    with _raises(ex.InvalidInputError, "dt"):
        tq.Configuration(planar).integrate(np.zeros(planar.nv), dt)


# ------------------------------------------------------ costs and gains
@pytest.mark.parametrize(
    "make, culprit",
    [
        (lambda: tq.FrameTask("end_effector", position_cost=-1.0), "position_cost"),
        (lambda: tq.FrameTask("end_effector", orientation_cost=[1, -1, 1]), "orientation_cost"),
        (lambda: tq.FrameTask("end_effector", gain=-0.5), "gain"),
        (lambda: tq.PostureTask(cost=-1.0), "cost"),
        (lambda: tq.PostureTask(gain=-0.1), "gain"),
        (lambda: tq.ComTask(cost=[-1.0, 1.0, 1.0]), "cost"),
        (lambda: tq.DampingTask(cost=-2.0), "cost"),
        (lambda: tq.LinearTask(np.eye(2), np.ones(2), cost=-1.0), "cost"),
        (lambda: tq.GradientTask([(-1.0, tq.PostureCost())]), "weight"),
        (lambda: tq.GradientTask([(1.0, tq.PostureCost())], alpha=-0.2), "alpha"),
        (lambda: tq.FrameTask("end_effector", gain=np.nan), "gain"),
    ],
)
def test_negative_or_non_finite_costs_and_gains(make, culprit):
    with _raises(ex.TaskDefinitionError, culprit):
        make()


def test_set_cost_and_gain_are_checked():
    task = tq.PostureTask()
    with _raises(ex.TaskDefinitionError, "gain"):
        task.set_gain(-1.0)
    with _raises(ex.TaskDefinitionError, "cost"):
        task.set_cost(-1.0)


def test_cost_vector_of_wrong_length(planar):
    task = tq.PostureTask(cost=[1.0, 2.0])  # planar fixture has 5 joints
    with _raises(ex.TaskDefinitionError, "2 costs", "5 rows"):
        task.compute_rows(tq.Configuration(planar), 0.01)


# ------------------------------------------------------------------ stacks
def test_empty_stack_and_level():
    with _raises(ex.StackError, "empty"):
        tq.Stack([])
    with _raises(ex.StackError, "level 2", "empty"):
        tq.Stack([[tq.DampingTask()], []])
    with _raises(ex.StackError, "not a taskqp task"):
        tq.Stack([[tq.DampingTask(), "posture"]])


def test_linear_task_shapes():
    with _raises(ex.ShapeError, "3 rows", "2 entries"):
        tq.LinearTask(np.ones((3, 4)), np.ones(2))
    stack = tq.Stack([[tq.LinearTask(np.ones((2, 4)), np.ones(2), name="reach")]])
    with _raises(ex.ShapeError, "reach", "4 columns", "nv=5"):
        tq.solve(stack, np.zeros(5), 0.01, method="nullspace")


# ----------------------------------------------------------- NaN targets
def test_nan_in_targets(planar):
    nan3 = np.array([0.0, np.nan, 0.0])
    with _raises(ex.NonFiniteError, "target"):
        tq.ComTask(target=nan3)
    q = planar.q0.copy()
    q[0] = np.nan
    with _raises(ex.NonFiniteError, "target"):
        tq.PostureTask(target=q)
    pose = pin.SE3.Identity()
    pose.translation = nan3
    with _raises(ex.InvalidInputError, "end_effector", "NaN"):
        tq.FrameTask("end_effector", pose)
    with _raises(ex.NonFiniteError, "b"):
        tq.LinearTask(np.eye(3), nan3)
    with _raises(ex.NonFiniteError, "A"):
        tq.LinearTask(np.diag(nan3), np.zeros(3))
    with _raises(ex.InvalidInputError, "pin.SE3"):
        tq.FrameTask("end_effector", target=[0.0, 1.0, 2.0])


def test_task_without_target(planar):
    with _raises(ex.TaskDefinitionError, "end_effector", "set_target"):
        tq.FrameTask("end_effector").compute_rows(tq.Configuration(planar), 0.01)
    with _raises(ex.TaskDefinitionError, "set_target"):
        tq.ComTask().compute_rows(tq.Configuration(planar), 0.01)


def test_posture_target_of_wrong_size(planar):
    with _raises(ex.ConfigurationError, "nq=5"):
        tq.PostureTask(target=np.zeros(3)).compute_rows(tq.Configuration(planar), 0.01)


# ----------------------------------------------- closed-form restrictions
def test_nullspace_refuses_limits_and_inequalities():
    stack = tq.Stack([[tq.LinearTask(np.eye(2), np.ones(2))]])
    with _raises(ex.UnsupportedError, "limits", "lexicographic"):
        tq.solve(stack, np.zeros(2), 0.01, method="nullspace", limits=[_Box()])
    ineq = tq.Stack([[tq.LinearTask(np.eye(2), np.ones(2))], [_Below(np.ones((1, 2)))]])
    with _raises(ex.UnsupportedError, "below", "level 2"):
        tq.solve(ineq, np.zeros(2), 0.01, method="nullspace")


def test_unknown_method():
    stack = tq.Stack([[tq.LinearTask(np.eye(2), np.ones(2))]])
    with _raises(ex.UnknownMethodError, "closed_form", "nullspace"):
        tq.solve(stack, np.zeros(2), 0.01, method="closed_form")


@pytest.mark.parametrize("eps", [-1e-4, np.nan])
def test_bad_eps(eps):
    with _raises(ex.InvalidInputError, "eps"):
        tq.truncated_pinv(np.eye(2), eps=eps)


# ------------------------------------------------- manipulability cost
def _jac(q):
    return np.array([[np.cos(q[0]), 1.0]])


def test_manipulability_cost_bad_arguments(planar):
    with _raises(ex.TaskDefinitionError, "method"):
        tq.ManipulabilityCost("end_effector", method="exact")
    with _raises(ex.TaskDefinitionError, "jacobian_derivative", "finite_difference"):
        tq.ManipulabilityCost(_jac, method="analytic")
    with _raises(ex.TaskDefinitionError, "delta"):
        tq.ManipulabilityCost(_jac, delta=0.0)
    with _raises(ex.TaskDefinitionError, "frame name or a function"):
        tq.ManipulabilityCost(3)
    with _raises(ex.TaskDefinitionError, "rows"):
        tq.ManipulabilityCost("end_effector", rows=[])
    with _raises(ex.ShapeError, "rows", "6 rows"):
        tq.ManipulabilityCost("end_effector", rows=[0, 7]).value(tq.Configuration(planar))
    with _raises(ex.ShapeError, "columns", "nv=3"):
        tq.ManipulabilityCost(_jac).value(tq.JointSpaceConfiguration(np.zeros(3)))
    with _raises(ex.NonFiniteError, "Jacobian"):
        tq.ManipulabilityCost(lambda q: np.full((1, 2), np.nan)).value(
            tq.JointSpaceConfiguration(np.zeros(2))
        )


def test_every_error_is_a_taskqp_error():
    for name in dir(ex):
        obj = getattr(ex, name)
        if isinstance(obj, type) and issubclass(obj, Exception) and obj.__module__ == ex.__name__:
            assert issubclass(obj, ex.TaskqpError), name
