"""The extension contracts: what a task or a limit must provide, checked when it is defined.

A task class that lacks its one method is refused when the class statement runs
(not at the first solve); the spellings tasks were written with before the
contract was enforced (two halves, a ``compute_bounds`` override) keep working
and give the same rows as the one-method spelling.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import taskqp as tq
from taskqp.exceptions import LimitError, TaskDefinitionError
from taskqp.limits.limit import Limit
from taskqp.tasks.task import BaseTask, InequalityRows

DT = 0.01
finite = st.floats(-10.0, 10.0, allow_nan=False, allow_infinity=False)


# ------------------------------------------------------------------ refused at definition
def test_task_without_its_method_is_refused_when_defined() -> None:
    with pytest.raises(TaskDefinitionError) as info:

        class Forgetful(tq.Task):
            def describe(self) -> str:
                return "no error, no Jacobian"

    message = str(info.value)
    assert "Forgetful" in message
    assert "compute_error_and_jacobian" in message
    assert "abstract=True" in message  # what to write for an intermediate base


@pytest.mark.parametrize(
    ("given_half", "missing_half"),
    [
        ("compute_error", "compute_jacobian"),
        ("compute_jacobian", "compute_error"),
    ],
)
def test_task_with_one_half_names_the_other(given_half: str, missing_half: str) -> None:
    body = {given_half: lambda self, configuration: np.zeros(1)}
    with pytest.raises(TaskDefinitionError) as info:
        type("HalfDone", (tq.Task,), body)
    message = str(info.value)
    assert "HalfDone" in message
    assert f"defines {given_half} but not {missing_half}" in message


def test_inequality_task_without_compute_inequality_is_refused_when_defined() -> None:
    with pytest.raises(TaskDefinitionError) as info:

        class NoBounds(tq.InequalityTask):
            pass

    assert "NoBounds" in str(info.value)
    assert "compute_inequality" in str(info.value)


def test_a_task_must_choose_its_kind() -> None:
    with pytest.raises(TaskDefinitionError, match=r"derive from taskqp\.Task"):

        class Neither(BaseTask):
            pass

    with pytest.raises(TaskDefinitionError, match="derive from InequalityTask"):

        class Pretends(tq.Task):
            is_inequality = True

            def compute_error_and_jacobian(self, configuration):
                return np.zeros(1), np.zeros((1, configuration.nv))


def test_abstract_base_is_allowed_and_its_subclass_checked() -> None:
    class Scaled(tq.Task, abstract=True):
        """An intermediate base: the error is a subclass's, scaled."""

        scale = 2.0

        def compute_jacobian(self, configuration):
            return self.scale * self.raw_jacobian(configuration)

    with pytest.raises(TypeError, match="Scaled"):
        Scaled()  # still abstract: nothing gives the error
    with pytest.raises(TaskDefinitionError, match="Unfinished"):

        class Unfinished(Scaled):  # neither the error nor the combined method
            pass

    class Done(Scaled):
        def compute_error(self, configuration):
            return self.scale * configuration.q[:1]

        def raw_jacobian(self, configuration):
            J = np.zeros((1, configuration.nv))
            J[0, 0] = 1.0
            return J

    e, J = Done().compute_error_and_jacobian(np.array([0.5, 0.0]))
    np.testing.assert_allclose(e, [1.0])
    np.testing.assert_allclose(J, [[2.0, 0.0]])


# ------------------------------------------------------------------ the spellings agree
class _Affine(tq.Task):
    """``e(q) = M q − c``, written as the one method."""

    def __init__(self, M: np.ndarray, c: np.ndarray, **kwargs) -> None:
        super().__init__(**kwargs)
        self.M, self.c = M, c

    def compute_error_and_jacobian(self, configuration):
        return self.M @ configuration.q - self.c, self.M


class _AffineHalves(tq.Task):
    """The same task written as the two halves."""

    def __init__(self, M: np.ndarray, c: np.ndarray, **kwargs) -> None:
        super().__init__(**kwargs)
        self.M, self.c = M, c

    def compute_error(self, configuration):
        return self.M @ configuration.q - self.c

    def compute_jacobian(self, configuration):
        return self.M


@given(
    M=arrays(float, (2, 3), elements=finite),
    c=arrays(float, 2, elements=finite),
    q=arrays(float, 3, elements=finite),
    gain=st.floats(0.0, 1.0),
)
def test_one_method_and_two_halves_give_the_rows_of_the_law(M, c, q, gain) -> None:
    """Both spellings give ``A = M``, ``b = −(gain/dt)(M q − c)``; each half of either."""
    one, halves = _Affine(M, c, gain=gain), _AffineHalves(M, c, gain=gain)
    expected_b = -(gain / DT) * (M @ q - c)
    for task in (one, halves):
        rows = task.compute_rows(q, DT)
        np.testing.assert_allclose(rows.A, M)
        np.testing.assert_allclose(rows.b, expected_b, rtol=1e-12, atol=1e-9)
        cfg = tq.JointSpaceConfiguration(q)
        np.testing.assert_allclose(task.compute_error(cfg), M @ q - c)
        np.testing.assert_allclose(task.compute_jacobian(cfg), M)


def test_one_method_task_solves_like_least_squares(rng: np.random.Generator) -> None:
    """A full-rank one-method task alone: the QP's v is the least-squares solution."""
    M, c, q = rng.standard_normal((2, 4)), rng.standard_normal(2), rng.standard_normal(4)
    v = tq.solve([[_Affine(M, c)]], q, DT, solver="daqp")
    expected = np.linalg.lstsq(M, -(M @ q - c) / DT, rcond=None)[0]
    # The cascade returns the minimum-norm v of the level: the same as lstsq's.
    np.testing.assert_allclose(v, expected, atol=1e-6)


class _BandByBounds(tq.InequalityTask):
    """``|v| ≤ limit`` given through compute_bounds (the spelling before the contract)."""

    def __init__(self, limit: float) -> None:
        super().__init__(name="band")
        self.limit = limit

    def compute_bounds(self, configuration, dt):
        n = configuration.nv
        return InequalityRows(
            np.eye(n), np.full(n, -self.limit), np.full(n, self.limit), np.ones(n), "band"
        )


def test_inequality_task_by_compute_bounds_still_bounds_the_velocity() -> None:
    target = np.array([1.0, -2.0, 0.5])
    pull = _Affine(np.eye(3), target, gain=1.0)  # asks v = (target − q)/dt = 100 target
    v = tq.solve([[_BandByBounds(3.0)], [pull]], np.zeros(3), DT, solver="daqp")
    # Each entry of the asked v lies outside the band: the velocity sits on it.
    np.testing.assert_allclose(v, 3.0 * np.sign(target), atol=1e-6)


# ------------------------------------------------------------------ limits
def test_limits_take_limit_instances_only() -> None:
    class Duck:
        def compute_bounds(self, configuration, dt):
            return -np.ones(configuration.nv), np.ones(configuration.nv)

    with pytest.raises(LimitError, match=r"subclass of taskqp\.limits\.Limit"):
        tq.Solver([[_Affine(np.eye(2), np.zeros(2))]], limits=[Duck()])


def test_limit_without_compute_bounds_cannot_be_made() -> None:
    class Empty(Limit):
        pass

    with pytest.raises(TypeError, match="compute_bounds"):
        Empty()


def test_minimal_limit_gets_the_rest_of_the_interface() -> None:
    """A limit that gives only compute_bounds runs through solve and reset."""

    class Slow(Limit):
        name = "slow"

        def compute_bounds(self, configuration, dt):
            return -0.5 * np.ones(configuration.nv), 0.5 * np.ones(configuration.nv)

    slow = Slow()
    assert slow.precedence == 2 and slow.outside_range(np.zeros(2)) == []
    solver = tq.Solver([[_Affine(np.eye(2), np.array([1.0, -1.0]))]], limits=[slow], solver="daqp")
    v = solver.solve(np.zeros(2), DT)
    np.testing.assert_allclose(v, [0.5, -0.5], atol=1e-6)
    solver.reset()
    np.testing.assert_allclose(solver.solve(np.zeros(2), DT), v, atol=1e-9)


def test_solver_names_its_backend() -> None:
    solver = tq.Solver([[_Affine(np.eye(2), np.zeros(2))]], solver="daqp")
    solver.solve(np.zeros(2), DT)
    assert solver.backend.name == solver.last_result.backend == "daqp"
    assert tq.Solver([[_Affine(np.eye(2), np.zeros(2))]], method="nullspace").backend is None


# ------------------------------------------------------------------ the guide's example
def test_add_a_task_guide_does_what_it_says(capsys: pytest.CaptureFixture[str]) -> None:
    """docs/guides/add_a_task.py: exact Jacobian, both levels met, the misspelling named."""
    import runpy
    from pathlib import Path

    script = Path(__file__).resolve().parents[1] / "docs" / "guides" / "add_a_task.py"
    ns = runpy.run_path(str(script), run_name="__main__")
    capsys.readouterr()
    assert ns["jacobian_error"] < 1e-8
    assert ns["tip_drift"] < 1e-9  # the first level holds the tip where it started
    assert ns["heading_error"] < 1e-6  # the second reaches its heading in the null space
    assert "Misspelt" in ns["refused"] and "compute_error_and_jacobian" in ns["refused"]


# ------------------------------------------------------------------ jacobian_error
def test_jacobian_error_agrees_with_an_independent_difference(panda, rng) -> None:
    """On a Panda frame task: small, and equal to the gap to tests/_fd.py's own differences."""
    from _fd import random_configuration, tangent_central_difference

    q = random_configuration(panda, rng)
    cfg = tq.Configuration(panda, q)
    task = tq.FrameTask("panda_hand", target=pin_pose(0.4, 0.1, 0.5))
    J = task.compute_jacobian(cfg)
    fd = tangent_central_difference(
        panda, q, lambda x: task.compute_error(tq.Configuration(panda, x))
    )
    independent = float(np.max(np.abs(J - fd)))
    measured = tq.testing.jacobian_error(task, cfg)
    assert measured < 1e-6
    assert abs(measured - independent) < 1e-8


def test_jacobian_error_shows_a_wrong_jacobian() -> None:
    """A Jacobian off by ``D`` (the error is linear): the reported error is ``max |D|``."""
    M = np.array([[1.0, 2.0, 0.0], [0.0, -1.0, 3.0]])
    D = np.array([[0.0, 0.5, 0.0], [0.0, 0.0, -0.25]])

    class Wrong(tq.Task):
        def compute_error_and_jacobian(self, configuration):
            return M @ configuration.q, M + D

    measured = tq.testing.jacobian_error(Wrong(), np.array([0.3, -0.2, 0.1]))
    np.testing.assert_allclose(measured, 0.5, atol=1e-8)


def pin_pose(x: float, y: float, z: float):
    import pinocchio as pin

    pose = pin.SE3.Identity()
    pose.translation = np.array([x, y, z])
    return pose
