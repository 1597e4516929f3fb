"""Starting outside, or exactly on, the joint limits: every backend recovers.

The robot's own limits must never make the QP infeasible (Pink + proxqp
reports a joint sitting exactly on its limit as infeasible). Panda and Talos
start with several joints past their limits or exactly on them, the stack
pulls those joints further out, and with ``ConfigurationLimit`` +
``VelocityLimit`` every backend, with both QP methods and the backend solving
every level (``fast_path=False``), must return a finite velocity that

- moves each joint that is outside back towards its range,
- does not push a joint that is on its limit further out,
- respects the velocity limits,

and a few closed-loop steps must shrink the violation at the promised rate:
per step, a joint's excess ``e`` past its limit becomes at most
``max(e − v_max·dt, (1 − gain)·e)`` (full speed back while far out, then the
distance shrinks geometrically; the stack keeps pushing out, so it never
overshoots inside).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from _backends import EXACT, FIRST_ORDER

import taskqp as tq
from taskqp.limits import ConfigurationLimit, VelocityLimit

# These tests start outside the joint limits on purpose: the warning is expected there.
pytestmark = pytest.mark.filterwarnings("ignore::taskqp.limits.configuration.OutsideLimitsWarning")

BACKENDS = [*EXACT, *FIRST_ORDER]
METHODS = ["lexicographic", "weighted"]
DT = 0.01
STEPS = 5
GAIN = 0.5


@dataclass
class Start:
    """A start state: q, which joints are outside / on which side, and the stack."""

    cfg: tq.Configuration
    stack: list
    constraints: list
    iq: np.ndarray  # q indices of the joints placed at or beyond a limit
    iv: np.ndarray  # their tangent indices
    side: np.ndarray  # +1: at/over the upper limit, -1: at/under the lower limit
    q_min: np.ndarray
    q_max: np.ndarray
    v_max: np.ndarray  # nv, inf where free


def _joint(model, name: str) -> tuple[int, int]:
    j = model.joints[model.getJointId(name)]
    return j.idx_q, j.idx_v


def _start(robot: tq.Robot, placement: dict[str, tuple[int, float]], frames=()) -> Start:
    """``placement``: joint -> (side, offset past the limit, rad; 0 = exactly on it)."""
    model = robot.model
    q = robot.q0.copy()
    iq, iv, side = [], [], []
    for name, (s, offset) in placement.items():
        i, k = _joint(model, name)
        q[i] = (
            model.upperPositionLimit[i] + offset if s > 0 else model.lowerPositionLimit[i] - offset
        )
        iq.append(i)
        iv.append(k)
        side.append(s)
    cfg = tq.Configuration(robot, q)
    constraints = []
    for frame in frames:
        task = tq.FrameTask(frame, name=frame)
        task.set_target_from_configuration(cfg)
        constraints.append(task)
    # The posture target lies 0.5 rad further out on every displaced joint,
    # so the soft stack pushes exactly the wrong way and only the limits hold.
    target = q.copy()
    target[iq] += 0.5 * np.asarray(side)
    stack = [[tq.PostureTask(target=target, cost=1.0, gain=1.0)], [tq.DampingTask(cost=1e-3)]]
    v_max = np.full(model.nv, np.inf)
    for j in range(1, model.njoints):
        joint = model.joints[j]
        if joint.nv == 1 and joint.nq == 1:
            v_max[joint.idx_v] = model.velocityLimit[joint.idx_v]
    return Start(
        cfg,
        stack,
        constraints,
        np.array(iq),
        np.array(iv),
        np.array(side),
        model.lowerPositionLimit.copy(),
        model.upperPositionLimit.copy(),
        v_max,
    )


def _excess(start: Start, q: np.ndarray) -> np.ndarray:
    """How far each displaced joint is past its limit (rad, >= 0)."""
    qi = q[start.iq]
    over = np.where(start.side > 0, qi - start.q_max[start.iq], start.q_min[start.iq] - qi)
    return np.maximum(over, 0.0)


PANDA_OUT = {
    "panda_joint1": (+1, 0.15),  # 0.15 rad past: more than one step at v_max can undo
    "panda_joint4": (+1, 0.004),  # past by less than one step's worth
    "panda_joint2": (-1, 0.05),
}
PANDA_ON = {"panda_joint6": (-1, 0.0), "panda_joint7": (+1, 0.0), "panda_joint3": (-1, 0.0)}
TALOS_OUT = {
    "arm_left_2_joint": (+1, 0.1),
    "arm_right_4_joint": (-1, 0.02),
    "head_1_joint": (+1, 0.05),
    "leg_left_1_joint": (-1, 0.01),  # a leg joint: the soles stay put, so the base must move
}
TALOS_ON = {
    "torso_2_joint": (+1, 0.0),
    "arm_left_4_joint": (-1, 0.0),
    "head_2_joint": (-1, 0.0),
    "leg_right_1_joint": (+1, 0.0),
}
SOLES = ("left_sole_link", "right_sole_link")


@pytest.fixture(scope="module")
def starts(panda: tq.Robot, talos: tq.Robot) -> dict:
    return {
        ("panda", "outside"): lambda: _start(panda, PANDA_OUT),
        ("panda", "on"): lambda: _start(panda, PANDA_ON),
        ("talos", "outside"): lambda: _start(talos, TALOS_OUT, SOLES),
        ("talos", "on"): lambda: _start(talos, TALOS_ON, SOLES),
    }


def _promised(start: Start, excess: np.ndarray) -> np.ndarray:
    """Largest excess allowed after one step from ``excess`` (see the module docstring)."""
    return np.maximum(excess - start.v_max[start.iv] * DT, (1.0 - GAIN) * excess)


def _tolerance(solver: tq.Solver) -> float:
    return max(1e-9, 10 * solver.backend.tolerance)


@pytest.mark.parametrize("where", ["outside", "on"])
@pytest.mark.parametrize("robot", ["panda", "talos"])
@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("backend", BACKENDS)
def test_every_backend_recovers(starts, robot, where, method, backend):
    start = starts[(robot, where)]()
    solver = tq.Solver(
        start.stack,
        method=method,
        solver=backend,
        limits=[ConfigurationLimit(gain=GAIN), VelocityLimit()],
        constraints=start.constraints,
        fast_path=False,
        project_constraints=False,  # the velocity law's recovery; the rows are checked below
    )
    cfg = start.cfg
    excess = [_excess(start, cfg.q)]
    for _ in range(STEPS):
        v = solver.solve(cfg, DT)
        tol = _tolerance(solver) * (1.0 + np.max(np.abs(v)))
        assert np.all(np.isfinite(v))
        bounded = np.isfinite(start.v_max)
        assert np.all(np.abs(v[bounded]) <= start.v_max[bounded] + tol), "velocity limit broken"
        inward = -start.side * v[start.iv]  # > 0: towards the inside of the range
        outside = excess[-1] > tol * DT  # beyond what the backend may round off
        assert np.all(inward[outside] > 0.0), f"joints {start.iq[outside]} not moving back"
        assert np.all(inward[~outside] >= -tol), "a joint on its limit was pushed out"
        for task in start.constraints:  # the soles hold while the joints recover
            rows = task.compute_rows(cfg, DT)
            assert np.linalg.norm(rows.A @ v - rows.b) < 1e-6
        cfg.integrate_inplace(v, DT)
        excess.append(_excess(start, cfg.q))
        assert np.all(excess[-1] <= _promised(start, excess[-2]) + tol * DT), (
            f"violation shrinks too slowly: {excess[-2]} -> {excess[-1]}"
        )
    excess = np.array(excess)
    if where == "outside":
        assert np.all(excess[-1] < excess[0]), f"violation did not shrink:\n{excess}"
    else:
        assert np.all(excess <= 1e-9), "a joint on its limit left its range"


@pytest.mark.parametrize("backend", BACKENDS)
def test_far_outside_moves_back_at_full_speed(panda, backend):
    """0.15 rad past with v_max·dt = 0.02 rad: the box is [v_max, v_max] on that joint."""
    start = _start(panda, PANDA_OUT)
    v = tq.solve(
        start.stack,
        start.cfg,
        DT,
        solver=backend,
        limits=[ConfigurationLimit(gain=GAIN), VelocityLimit()],
        fast_path=False,
    )
    k = start.iv[0]
    assert v[k] == pytest.approx(-start.v_max[k], abs=1e-5)


@pytest.mark.parametrize("method", METHODS)
def test_default_fast_path_recovers_at_the_promised_rate(panda, method):
    start = _start(panda, {**PANDA_OUT, **PANDA_ON})
    limits = [ConfigurationLimit(gain=GAIN), VelocityLimit()]
    cfg = start.cfg
    excess = _excess(start, cfg.q)
    bound = excess.copy()
    for _ in range(20):
        cfg.integrate_inplace(tq.solve(start.stack, cfg, DT, method=method, limits=limits), DT)
        bound = _promised(start, bound)
        excess = _excess(start, cfg.q)
        assert np.all(excess <= bound + 1e-12)
    # 0.15 rad past: 7 steps at v_max, then 13 halvings of the last ~0.02 rad.
    assert excess.max() < 1e-5
