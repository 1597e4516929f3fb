"""Limits: bound formulas checked against the model, the recovery rule, bad input."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import taskqp as tq
from taskqp.backends import QP, get_backend
from taskqp.exceptions import InvalidInputError, LimitError
from taskqp.limits import velocity_box

DT = 0.01


def expected_position_bounds(model: pin.Model, q: np.ndarray, gain: float, dt: float):
    """The formula, evaluated joint by joint through Pinocchio's per-joint index tables."""
    lower = np.full(model.nv, -np.inf)
    upper = np.full(model.nv, np.inf)
    for j in range(1, model.njoints):
        if model.nqs[j] != 1 or model.nvs[j] != 1:
            continue  # free-flyer, spherical, continuous: free
        iq, iv = model.idx_qs[j], model.idx_vs[j]
        lo, hi = model.lowerPositionLimit[iq], model.upperPositionLimit[iq]
        if abs(lo) < 1e10:
            lower[iv] = gain * (lo - q[iq]) / dt
        if abs(hi) < 1e10:
            upper[iv] = gain * (hi - q[iq]) / dt
    return lower, upper


def random_q_inside(robot: tq.Robot, rng: np.random.Generator) -> np.ndarray:
    model = robot.model
    q = robot.q0.copy()
    for j in range(1, model.njoints):
        if model.nqs[j] == 1:
            iq = model.idx_qs[j]
            lo, hi = model.lowerPositionLimit[iq], model.upperPositionLimit[iq]
            q[iq] = rng.uniform(lo, hi)
    return q


# ---------------------------------------------------------------- formulas
@pytest.mark.parametrize("robot_name", ["panda", "talos"])
@pytest.mark.parametrize("gain", [0.5, 1.0, 0.1])
def test_configuration_limit_matches_the_formula(robot_name: str, gain: float, rng) -> None:
    robot = tq.Robot.from_example(robot_name)
    cfg = tq.Configuration(robot, random_q_inside(robot, rng))
    lower, upper = tq.ConfigurationLimit(gain=gain).compute_bounds(cfg, DT)
    exp_lo, exp_hi = expected_position_bounds(robot.model, cfg.q, gain, DT)
    np.testing.assert_allclose(lower, exp_lo, rtol=1e-14)
    np.testing.assert_allclose(upper, exp_hi, rtol=1e-14)
    assert np.all(lower <= 0.0) and np.all(upper >= 0.0)  # inside: standing still is allowed
    if robot.has_floating_base:
        assert np.all(np.isinf(lower[:6])) and np.all(np.isinf(upper[:6]))


@pytest.mark.parametrize("robot_name", ["panda", "talos"])
def test_velocity_limit_defaults_to_model_limits_on_one_dof_joints(robot_name: str) -> None:
    robot = tq.Robot.from_example(robot_name)
    model = robot.model
    cfg = tq.Configuration(robot)
    lower, upper = tq.VelocityLimit().compute_bounds(cfg, DT)
    for j in range(1, model.njoints):
        iv, nv = model.idx_vs[j], model.nvs[j]
        if model.nqs[j] == 1 and nv == 1:
            assert upper[iv] == model.velocityLimit[iv] and lower[iv] == -model.velocityLimit[iv]
        else:
            assert np.all(np.isinf(upper[iv : iv + nv])), model.names[j]


def test_velocity_limit_array_bounds_a_floating_base_on_purpose(talos) -> None:
    cfg = tq.Configuration(talos)
    v_max = np.linspace(0.5, 2.0, cfg.nv)
    lower, upper = tq.VelocityLimit(v_max=v_max).compute_bounds(cfg, DT)
    np.testing.assert_array_equal(upper, v_max)
    np.testing.assert_array_equal(lower, -v_max)


def test_acceleration_limit_tracks_the_previous_velocity(panda) -> None:
    cfg = tq.Configuration(panda)
    limit = tq.AccelerationLimit(a_max=20.0)
    lower, upper = limit.compute_bounds(cfg, DT)
    np.testing.assert_allclose(upper, np.full(7, 0.2))  # from rest
    np.testing.assert_allclose(lower, np.full(7, -0.2))
    v_prev = np.linspace(-1.0, 1.0, 7)
    limit.set_previous_velocity(v_prev)
    lower, upper = limit.compute_bounds(cfg, DT)
    np.testing.assert_allclose(lower, v_prev - 0.2)
    np.testing.assert_allclose(upper, v_prev + 0.2)
    limit.reset()
    np.testing.assert_allclose(limit.compute_bounds(cfg, DT)[1], np.full(7, 0.2))
    per_joint = tq.AccelerationLimit(a_max=np.arange(1.0, 8.0))
    np.testing.assert_allclose(per_joint.compute_bounds(cfg, DT)[1], np.arange(1.0, 8.0) * DT)


def test_continuous_and_free_flyer_joints_stay_free() -> None:
    model = pin.Model()
    base = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "base")
    wheel = model.addJoint(base, pin.JointModelRUBZ(), pin.SE3.Identity(), "wheel")
    model.addJoint(
        wheel,
        pin.JointModelRX(),
        pin.SE3.Identity(),
        "elbow",
        np.array([10.0]),
        np.array([3.0]),
        np.array([-1.0]),
        np.array([1.0]),
    )
    cfg = tq.Configuration(tq.Robot(model))
    assert cfg.nv == 8  # 6 + wheel + elbow
    lower, upper = tq.ConfigurationLimit(gain=1.0).compute_bounds(cfg, DT)
    assert np.all(np.isinf(lower[:7])) and np.all(np.isinf(upper[:7]))
    assert lower[7] == pytest.approx(-1.0 / DT) and upper[7] == pytest.approx(1.0 / DT)
    v_hi = tq.VelocityLimit().compute_bounds(cfg, DT)[1]
    assert np.all(np.isinf(v_hi[:7])) and v_hi[7] == 3.0


# ---------------------------------------------------------------- combining
def test_velocity_box_is_the_intersection_when_limits_agree(panda, rng) -> None:
    cfg = tq.Configuration(panda, random_q_inside(panda, rng))
    limits = [tq.ConfigurationLimit(), tq.VelocityLimit(), tq.AccelerationLimit(30.0)]
    box = velocity_box(limits, cfg, DT)
    bounds = [lim.compute_bounds(cfg, DT) for lim in limits]
    lo = np.max([b[0] for b in bounds], axis=0)
    hi = np.min([b[1] for b in bounds], axis=0)
    if np.all(lo <= hi):
        np.testing.assert_array_equal(box.lower, lo)
        np.testing.assert_array_equal(box.upper, hi)
        assert box.clipped.size == 0
    names = {"configuration", "velocity", "acceleration"}
    for i in range(cfg.nv):
        assert box.lower_source[i] in names and box.upper_source[i] in names
        which = [b[0][i] for b in bounds].index(box.lower[i])
        assert box.lower_source[i] == limits[which].name


def test_joint_past_its_limit_gets_a_bound_that_moves_it_back(panda) -> None:
    model = panda.model
    j = 3  # panda_joint4: [-3.0718, -0.0698]
    q_max = model.upperPositionLimit[j]
    v_max = model.velocityLimit[j]
    limits = [tq.ConfigurationLimit(gain=0.5), tq.VelocityLimit()]
    cases = {"on": 0.0, "slightly past": 0.01, "far past": 1.0}
    for label, excess in cases.items():
        q = panda.q0.copy()
        q[j] = q_max + excess
        cfg = tq.Configuration(panda, q)
        box = velocity_box(limits, cfg, DT)
        cfg_upper = 0.5 * (q_max - q[j]) / DT
        # the rule: upper = max(cfg_upper, lower_vel), lower stays the physical one
        assert box.upper[j] == pytest.approx(max(cfg_upper, -v_max)), label
        assert box.lower[j] == pytest.approx(-v_max), label
        assert box.lower[j] <= box.upper[j] <= 0.0, label
        assert (j in box.clipped) == (cfg_upper < -v_max), label
        # The QP "stand as still as allowed" is feasible and does not push further out.
        v = get_backend("daqp").solve(QP(np.eye(7), np.zeros(7), lb=box.lower, ub=box.upper))
        assert v[j] <= 0.0, label
        if excess > 0:
            assert cfg.integrate(v, DT)[j] < q[j], label


def test_every_joint_outside_its_limits_still_gives_a_feasible_qp(talos, rng) -> None:
    model = talos.model
    q = talos.q0.copy()
    for j in range(1, model.njoints):
        if model.nqs[j] == 1:
            iq = model.idx_qs[j]
            span = model.upperPositionLimit[iq] - model.lowerPositionLimit[iq]
            side = rng.choice([-1.0, 1.0])
            edge = model.upperPositionLimit[iq] if side > 0 else model.lowerPositionLimit[iq]
            q[iq] = edge + side * rng.uniform(0.0, 0.5) * span
    cfg = tq.Configuration(talos, q)
    limits = [tq.ConfigurationLimit(), tq.VelocityLimit(), tq.AccelerationLimit(5.0)]
    box = velocity_box(limits, cfg, DT)
    assert np.all(box.lower <= box.upper)
    acc_lo, acc_hi = limits[2].compute_bounds(cfg, DT)
    vel_lo, vel_hi = limits[1].compute_bounds(cfg, DT)
    # Physical limits are never relaxed.
    assert np.all(box.lower >= np.maximum(acc_lo, vel_lo) - 1e-15)
    assert np.all(box.upper <= np.minimum(acc_hi, vel_hi) + 1e-15)
    v = get_backend("daqp").solve(QP(np.eye(cfg.nv), np.zeros(cfg.nv), lb=box.lower, ub=box.upper))
    assert np.all(v >= box.lower - 1e-12) and np.all(v <= box.upper + 1e-12)


def test_acceleration_yields_to_velocity_limits() -> None:
    cfg = tq.JointSpaceConfiguration(np.zeros(2))
    acc = tq.AccelerationLimit(a_max=10.0)
    acc.set_previous_velocity([5.0, 0.0])  # far above v_max = 1
    box = velocity_box([acc, tq.VelocityLimit(v_max=np.ones(2))], cfg, DT)
    np.testing.assert_allclose(box.lower, [1.0, -0.1])
    np.testing.assert_allclose(box.upper, [1.0, 0.1])
    assert box.clipped.tolist() == [0]


def test_box_reports_active_sides(panda) -> None:
    cfg = tq.Configuration(panda)
    box = velocity_box([tq.VelocityLimit()], cfg, DT)
    v = np.zeros(7)
    v[2] = box.upper[2]
    v[5] = box.lower[5]
    assert box.active(v) == [(2, "upper", "velocity"), (5, "lower", "velocity")]


# ---------------------------------------------------------------- plain arrays
def test_plain_array_configuration_with_explicit_arrays() -> None:
    q = np.array([0.0, 0.9, -1.2])
    q_min, q_max = -np.ones(3), np.ones(3)
    cfg = tq.JointSpaceConfiguration(q)
    lower, upper = tq.ConfigurationLimit(0.5, q_min, q_max).compute_bounds(cfg, DT)
    np.testing.assert_allclose(lower, 0.5 * (q_min - q) / DT)
    np.testing.assert_allclose(upper, 0.5 * (q_max - q) / DT)
    hi = tq.VelocityLimit(v_max=[1.0, 2.0, np.inf]).compute_bounds(cfg, DT)[1]
    np.testing.assert_array_equal(hi, [1.0, 2.0, np.inf])
    box = velocity_box(
        [tq.ConfigurationLimit(0.5, q_min, q_max), tq.VelocityLimit(v_max=np.full(3, 5.0))],
        cfg,
        DT,
    )
    # q[2] = -1.2 is past q_min = -1: lower = 20 > v_max = 5, so the box is [5, 5].
    assert box.lower[2] == box.upper[2] == 5.0


@pytest.mark.parametrize(
    "limit", [tq.ConfigurationLimit(), tq.VelocityLimit()], ids=["configuration", "velocity"]
)
def test_plain_array_configuration_without_arrays_asks_for_them(limit) -> None:
    with pytest.raises(LimitError, match="plain joint vector"):
        limit.compute_bounds(tq.JointSpaceConfiguration(np.zeros(3)), DT)


# ---------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: tq.ConfigurationLimit(q_min=[0.0, 1.0], q_max=[1.0, 0.5]), "q\\[1\\]"),
        (lambda: tq.ConfigurationLimit(q_min=[np.nan], q_max=[1.0]), "NaN"),
        (lambda: tq.ConfigurationLimit(q_min=[0.0]), "both"),
        (lambda: tq.ConfigurationLimit(gain=0.0), "gain"),
        (lambda: tq.ConfigurationLimit(gain=1.5), "gain"),
        (lambda: tq.VelocityLimit(v_max=[1.0, 0.0]), "v\\[1\\]"),
        (lambda: tq.VelocityLimit(v_max=[np.nan]), "v\\[0\\]"),
        (lambda: tq.VelocityLimit(v_max=-1.0), "> 0"),
        (lambda: tq.AccelerationLimit(a_max=0.0), "> 0"),
    ],
)
def test_ill_defined_limits_raise_limit_error(make, match: str) -> None:
    with pytest.raises(LimitError, match=match):
        make()


def test_sizes_that_do_not_match_the_configuration(panda) -> None:
    cfg = tq.Configuration(panda)
    with pytest.raises(LimitError, match="nq=7"):
        tq.ConfigurationLimit(q_min=np.zeros(3), q_max=np.ones(3)).compute_bounds(cfg, DT)
    with pytest.raises(LimitError, match="nv=7"):
        tq.VelocityLimit(v_max=np.ones(3)).compute_bounds(cfg, DT)
    acc = tq.AccelerationLimit(1.0)
    acc.set_previous_velocity(np.zeros(3))
    with pytest.raises(LimitError, match="reset"):
        acc.compute_bounds(cfg, DT)
    with pytest.raises(InvalidInputError, match="dt"):
        tq.ConfigurationLimit().compute_bounds(cfg, 0.0)


def test_model_with_crossed_limits_names_the_joint(panda) -> None:
    model = panda.model.copy()
    model.lowerPositionLimit[2] = 3.0  # above its upper limit 2.8973
    cfg = tq.Configuration(tq.Robot(model, panda.q0))
    with pytest.raises(LimitError, match="panda_joint3"):
        tq.ConfigurationLimit().compute_bounds(cfg, DT)


class _ReusedBuffers(tq.limits.Limit):
    """A user limit that hands out the same two arrays every step, rewritten in place."""

    name = "reused"

    def __init__(self, nv: int) -> None:
        self.lo, self.hi = np.full(nv, -1.0), np.full(nv, 1.0)

    def compute_bounds(self, configuration, dt):
        return self.lo, self.hi


def test_sources_asked_late_describe_their_own_step() -> None:
    """Which limit set a side is worked out on demand; a later step must not change it."""
    cfg = tq.JointSpaceConfiguration(np.zeros(2))
    user = _ReusedBuffers(2)
    limits = [tq.VelocityLimit(v_max=np.array([0.5, 2.0])), user]
    first = velocity_box(limits, cfg, DT)
    user.lo[:] = -0.1  # the next step rewrites the user's buffers
    user.hi[:] = 0.1
    second = velocity_box(limits, cfg, DT)
    assert list(first.upper_source) == [limits[0].name or "VelocityLimit#0", "reused"]
    assert list(second.upper_source) == ["reused", "reused"]
    np.testing.assert_allclose(first.upper, [0.5, 1.0])
    np.testing.assert_allclose(second.upper, [0.1, 0.1])
