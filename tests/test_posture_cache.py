"""PostureTask's per-model caches (validated target, constant selection Jacobian) stay correct.

The Jacobian is compared with Pinocchio's dDifference (the general formula the
cache replaces for one-DoF joints), and bad targets must raise on every path
that can reach the cache: a new target, the same task on another robot.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import taskqp as tq
from taskqp.exceptions import ConfigurationError


@pytest.mark.parametrize("include_floating_base", [False, True])
def test_posture_jacobian_matches_ddifference(include_floating_base: bool) -> None:
    rng = np.random.default_rng(5)
    robot = tq.Robot.from_example("talos")
    model = robot.model
    task = tq.PostureTask(include_floating_base=include_floating_base)
    for _ in range(3):
        cfg = tq.Configuration(robot, pin.integrate(model, robot.q0, rng.normal(0, 0.3, model.nv)))
        task.set_target(pin.integrate(model, robot.q0, rng.normal(0, 0.3, model.nv)))
        idx = np.arange(model.nv) if include_floating_base else np.arange(6, model.nv)
        full = pin.dDifference(model, task.target, cfg.q, pin.ARG1)
        np.testing.assert_allclose(task.compute_jacobian(cfg), full[idx], atol=1e-12)
        np.testing.assert_allclose(
            task.compute_error(cfg), pin.difference(model, task.target, cfg.q)[idx], atol=1e-12
        )


def test_cached_posture_jacobian_cannot_be_written() -> None:
    robot = tq.Robot.from_example("panda")
    J = tq.PostureTask().compute_jacobian(tq.Configuration(robot))
    with pytest.raises(ValueError):
        J[0, 0] = 2.0


def test_bad_target_is_caught_after_a_good_one_and_on_another_robot() -> None:
    talos, panda = tq.Robot.from_example("talos"), tq.Robot.from_example("panda")
    task = tq.PostureTask(target=talos.q0.copy())
    task.compute_rows(tq.Configuration(talos), 0.01)  # validated and cached for Talos
    with pytest.raises(ConfigurationError, match="nq=7"):
        task.compute_rows(tq.Configuration(panda), 0.01)  # Talos's target on a Panda
    bad = talos.q0.copy()
    bad[3:7] = 0.0  # not a unit quaternion
    task.set_target(bad)
    with pytest.raises(ConfigurationError, match="quaternion"):
        task.compute_rows(tq.Configuration(talos), 0.01)
    with pytest.raises(ConfigurationError, match="quaternion"):
        task.compute_jacobian(tq.Configuration(talos))
