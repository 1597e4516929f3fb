"""The one-call step (``taskqp._step``): Pinocchio's C++ library inside the kernel.

Held against independent computations: pin's Python module for the kinematics,
each task's own ``compute_rows`` and :func:`taskqp.limits.velocity_box` for the
rows and the box, the Python reference formulation on DAQP for whole steps, and
the kernel called from Python (``one_call=False``) for bit-for-bit equality.
"""

from __future__ import annotations

import contextlib
import warnings

import numpy as np
import pinocchio as pin
import pytest
from _pull_task import PullTask
from _reference import level_equality_rows

import taskqp as tq
from taskqp import kernel
from taskqp.kernel import step as step_kernel
from taskqp.limits import velocity_box

pytestmark = pytest.mark.skipif(
    not step_kernel.available(), reason=f"the one-call step is not in use: {step_kernel.reason()}"
)

DT = 0.01


# ----------------------------------------------------------------- robots
def _random_urdf(rng: np.random.Generator, links: int = 7) -> str:
    """A random tree: revolute, prismatic and continuous joints on random axes and origins."""
    kinds = ["revolute", "prismatic", "continuous"]
    parts = ['<robot name="random">', '<link name="link0"/>']
    for i in range(1, links + 1):
        parent = int(rng.integers(0, i))
        kind = kinds[int(rng.integers(0, 3))]
        axis = rng.standard_normal(3)
        axis /= np.linalg.norm(axis)
        xyz = " ".join(f"{x:.6f}" for x in rng.uniform(-0.3, 0.3, 3))
        rpy = " ".join(f"{x:.6f}" for x in rng.uniform(-1.0, 1.0, 3))
        limit = (
            ""
            if kind == "continuous"
            else f'<limit lower="-1.5" upper="1.2" effort="10" velocity="{rng.uniform(1, 3):.3f}"/>'
        )
        parts += [
            f'<link name="link{i}"><inertial><mass value="{rng.uniform(0.5, 2):.4f}"/>'
            f'<origin xyz="{xyz}"/><inertia ixx="0.01" iyy="0.02" izz="0.015" ixy="0" ixz="0" '
            'iyz="0"/></inertial></link>',
            f'<joint name="joint{i}" type="{kind}"><parent link="link{parent}"/>'
            f'<child link="link{i}"/><origin xyz="{xyz}" rpy="{rpy}"/>'
            f'<axis xyz="{" ".join(f"{a:.6f}" for a in axis)}"/>{limit}</joint>',
        ]
    parts.append("</robot>")
    return "\n".join(parts)


@pytest.fixture(scope="module")
def random_robot(tmp_path_factory) -> tq.Robot:
    path = tmp_path_factory.mktemp("urdf") / "random.urdf"
    path.write_text(_random_urdf(np.random.default_rng(23)))
    return tq.Robot.from_urdf(path, floating_base=True)


@pytest.fixture(params=["panda", "talos", "planar", "random_robot"])
def robot(request) -> tq.Robot:
    return request.getfixturevalue(request.param)


def _random_q(robot: tq.Robot, rng: np.random.Generator) -> np.ndarray:
    """A valid q drawn from ``rng`` (pin.randomConfiguration has its own generator)."""
    model = robot.model
    q = pin.integrate(model, robot.q0, rng.uniform(-0.8, 0.8, model.nv))
    lo, hi = model.lowerPositionLimit, model.upperPositionLimit
    one_dof = [
        model.joints[j].idx_q
        for j in range(1, model.njoints)
        if model.joints[j].nq == 1 and model.joints[j].nv == 1
    ]
    q[one_dof] = np.clip(q[one_dof], lo[one_dof], hi[one_dof])
    return q


def _frames(robot: tq.Robot) -> list[str]:
    names = [f.name for f in robot.model.frames if f.name != "universe"]
    return [names[-1], names[len(names) // 2]]


# ------------------------------------------------------- model, kinematics
@pytest.mark.parametrize("binary", [False, True])
def test_the_kernel_holds_the_same_model_and_its_kinematics_equal_pins(robot, binary, rng):
    model = robot.model
    twin = step_kernel.copy_model(model, binary=binary)
    assert (twin.nq, twin.nv, twin.nframes) == (model.nq, model.nv, model.nframes)
    data = model.createData()
    for _ in range(3):
        q = _random_q(robot, rng)
        twin.kinematics(q, True)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        jcom = pin.jacobianCenterOfMass(model, data, q, False)
        for fid in range(model.nframes):
            np.testing.assert_array_equal(twin.frame_placement(fid), data.oMf[fid].homogeneous)
        np.testing.assert_array_equal(twin.joint_jacobian(), data.J)
        np.testing.assert_array_equal(twin.com(), data.com[0])
        np.testing.assert_array_equal(twin.com_jacobian(), jcom)
        v = rng.standard_normal(model.nv)
        np.testing.assert_array_equal(twin.integrate(q, v, DT), pin.integrate(model, q, v * DT))


# ------------------------------------------------------------------ rows
def _built_in_stack(robot: tq.Robot, cfg: tq.Configuration, rng: np.random.Generator):
    """Frame, CoM, posture and damping tasks, with zero and per-axis costs and moved targets."""
    first, second = _frames(robot)
    hand = tq.FrameTask(first, position_cost=[1.0, 0.0, 2.0], orientation_cost=0.5, gain=0.4)
    target = cfg.get_transform_frame_to_world(first)
    target.translation += rng.uniform(-0.1, 0.1, 3)
    hand.set_target(target)
    hand.set_feedforward(rng.standard_normal(6))
    other = tq.FrameTask(second, position_cost=0.0, orientation_cost=1.0, gain=0.7)
    other.set_target_from_configuration(cfg)
    com = tq.ComTask(cost=[1.0, 2.0, 0.0], gain=0.3)
    com.set_target(cfg.get_com_in_world() + rng.uniform(-0.05, 0.05, 3))
    posture = tq.PostureTask(cost=0.1, gain=0.5, target=_random_q(robot, rng))
    damping = tq.DampingTask(cost=1e-3)
    return tq.Stack([[hand, com], [other], [posture, damping]])


def test_compiled_rows_and_box_equal_the_python_tasks_and_limits(robot, rng):
    cfg = tq.Configuration(robot)
    stack = _built_in_stack(robot, cfg, rng)
    acceleration = tq.AccelerationLimit(40.0)
    limits = [tq.ConfigurationLimit(gain=0.5), tq.VelocityLimit(), acceleration]
    solver = tq.Solver(stack, limits=limits)
    for _ in range(4):
        cfg.update(_random_q(robot, rng))
        solver.solve(cfg, DT)
        plan = solver._impl.plan
        assert plan is not None and not plan.mixed and plan.owns_box
        layout = solver.layout
        for k, level in enumerate(stack):
            A_ref, b_ref, _ = level_equality_rows(level, cfg, DT)
            A, b = layout.level(k).weighted
            np.testing.assert_allclose(A, A_ref, rtol=0, atol=1e-12 * (1 + np.abs(A_ref).max()))
            np.testing.assert_allclose(b, b_ref, rtol=0, atol=1e-12 * (1 + np.abs(b_ref).max()))
        # The box at the step's q, with the previous velocity the step had.
        acceleration.v_prev = plan._accelerations[0][1].copy()
        box = velocity_box(limits, cfg, DT)
        np.testing.assert_array_equal(layout.lb, box.lower)
        np.testing.assert_array_equal(layout.ub, box.upper)
        hard = solver.last_result.hard
        np.testing.assert_array_equal(hard.lb, box.lower)
        assert list(hard.box.lower_source) == list(box.lower_source)
        assert list(hard.box.upper_source) == list(box.upper_source)
        np.testing.assert_array_equal(hard.box.clipped, box.clipped)
        acceleration.set_previous_velocity(solver.last_velocity)


def _more_kinds_stack(robot: tq.Robot, cfg: tq.Configuration, rng: np.random.Generator):
    """Relative frame, joint coupling and linear tasks beside a frame task."""
    first, second = _frames(robot)
    relative = tq.RelativeFrameTask(first, second, position_cost=[1.0, 2.0, 0.0], gain=0.6)
    pose = cfg.get_transform(first, second)
    pose.translation += rng.uniform(-0.05, 0.05, 3)
    relative.set_target(pose)
    relative.set_feedforward(rng.standard_normal(6))
    model = robot.model
    one_dof = [
        str(model.names[j])
        for j in range(1, model.njoints)
        if model.joints[j].nq == 1 and model.joints[j].nv == 1
    ]
    coupling = tq.JointCouplingTask(one_dof[:2], [1.0, -0.5], offset=0.1, gain=0.4)
    linear = tq.LinearTask(
        rng.standard_normal((3, model.nv)), rng.standard_normal(3), cost=[1.0, 0.0, 3.0]
    )
    hand = tq.FrameTask(second, gain=0.5)
    hand.set_target_from_configuration(cfg)
    return tq.Stack([[relative, coupling], [linear, hand], [tq.DampingTask(cost=1e-2)]])


def test_more_compiled_kinds_equal_the_python_tasks(robot, rng):
    cfg = tq.Configuration(robot)
    stack = _more_kinds_stack(robot, cfg, rng)
    solver = tq.Solver(stack, method="weighted")
    linear = stack[1].tasks[0]
    for _ in range(3):
        cfg.update(_random_q(robot, rng))
        linear.set_rows(rng.standard_normal(linear.A.shape), rng.standard_normal(3))
        solver.solve(cfg, DT)
        plan = solver._impl.plan
        assert plan is not None and not plan.mixed  # every block written in C++
        for k, level in enumerate(stack):
            A_ref, b_ref, _ = level_equality_rows(level, cfg, DT)
            A, b = solver.layout.level(k).weighted
            np.testing.assert_allclose(A, A_ref, rtol=0, atol=1e-12 * (1 + np.abs(A_ref).max()))
            np.testing.assert_allclose(b, b_ref, rtol=0, atol=1e-12 * (1 + np.abs(b_ref).max()))


@pytest.mark.parametrize("method", ["lexicographic", "weighted"])
def test_compiled_inequality_rows_equal_the_python_tasks(robot, method, rng):
    """ComBoxTask and LinearInequalityTask in a level and as hard constraints."""
    cfg = tq.Configuration(robot)
    com = cfg.get_com_in_world()
    below, above = np.array([0.02, 0.5, np.inf]), np.array([0.5, 0.03, np.inf])
    soft_box = tq.ComBoxTask(com - below, com + above, gain=0.3)
    hard_box = tq.ComBoxTask(com - 0.4, com + 0.4, gain=0.5, name="hard box")
    nv = robot.model.nv
    rate = tq.LinearInequalityTask(
        rng.standard_normal((2, nv)), lower=[-0.1, -np.inf], upper=[0.2, 0.3], cost=[1.0, 4.0]
    )
    hand = tq.FrameTask(_frames(robot)[0], gain=0.5)
    hand.set_target_from_configuration(cfg)
    stack = tq.Stack([[soft_box, rate], [hand, tq.PostureTask(cost=0.1)]])
    limits = [tq.ConfigurationLimit(), tq.VelocityLimit(v_max=np.full(nv, 3.0))]

    start = hand.target.copy()

    def run(**options):
        cfg.update(robot.q0)
        solver = tq.Solver(stack, method=method, limits=limits, constraints=[hard_box], **options)
        out = []
        for i in range(4):
            target = start.copy()
            target.translation = start.translation + 0.01 * np.array([1.0, -1.0, 0.5]) * i
            hand.set_target(target)
            out.append(solver.solve(cfg, DT).copy())
            if not options:  # the one-call step: its rows against the Python tasks' own
                plan = solver._impl.plan
                assert plan is not None and not plan.mixed
                layout = solver.layout
                assert len(plan.level_inequalities) == 2
                for blk in plan.level_inequalities:
                    ref = blk.task.compute_bounds(cfg, DT)
                    rows = slice(blk.start, blk.stop)
                    np.testing.assert_array_equal(layout.Ai[rows], ref.A)
                    np.testing.assert_array_equal(layout.lower[rows], ref.lower)
                    np.testing.assert_array_equal(layout.upper[rows], ref.upper)
                    np.testing.assert_array_equal(layout.cost[rows], ref.cost)
                (blk,) = plan.hard_inequalities
                ref = hard_box.compute_bounds(cfg, DT)
                np.testing.assert_array_equal(layout.C, ref.A)
                np.testing.assert_array_equal(layout.l, ref.lower)
                np.testing.assert_array_equal(layout.u, ref.upper)
            cfg.integrate_inplace(out[-1], DT)
        return np.array(out)

    one_call = run()
    np.testing.assert_array_equal(one_call, run(one_call=False))
    reference = run(solver="daqp")
    np.testing.assert_allclose(
        one_call, reference, rtol=0, atol=1e-7 * (1 + np.abs(reference).max())
    )


# ------------------------------------------------------------ whole steps
def _track(robot, method, rng, steps=6, **options):
    """Velocities of a moving-target run, and the solver."""
    cfg = tq.Configuration(robot)
    stack = _built_in_stack(robot, cfg, np.random.default_rng(5))
    limits = options.pop("limits", [])
    solver = tq.Solver(stack, method=method, limits=limits, **options)
    hand = stack[0].tasks[0]
    start = hand.target.copy()
    out = []
    for i in range(steps):
        moved = start.copy()
        moved.translation = start.translation + 0.01 * np.array([0.0, np.sin(i), 1 - np.cos(i)])
        hand.set_target(moved)
        v = solver.solve(cfg, DT)
        out.append(v.copy())
        cfg.integrate_inplace(v, DT)
    return np.array(out), solver, cfg


@pytest.mark.parametrize("method", ["lexicographic", "weighted"])
def test_whole_step_equals_the_python_reference_where_nothing_binds(robot, method, rng):
    fast, solver, _ = _track(robot, method, rng)
    assert solver._impl.plan is not None and not solver._impl.plan.mixed
    reference, _, _ = _track(robot, method, rng, solver="daqp")
    scale = 1.0 + np.abs(reference).max()
    np.testing.assert_allclose(fast, reference, rtol=0, atol=1e-9 * scale)


@pytest.mark.parametrize("method", ["lexicographic", "weighted"])
def test_whole_step_is_bit_for_bit_the_kernel_called_from_python(panda, talos, method, rng):
    for robot in (panda, talos):
        limits = [tq.ConfigurationLimit(), tq.VelocityLimit()]
        one, solver, _ = _track(robot, method, rng, limits=list(limits))
        assert solver._impl.plan is not None
        two, other, _ = _track(robot, method, rng, limits=list(limits), one_call=False)
        assert other._impl.plan is None
        np.testing.assert_array_equal(one, two)


@pytest.mark.parametrize("method", ["lexicographic", "weighted"])
def test_what_changes_between_steps_reaches_the_step(panda, method, rng):
    """Gains, dt, feed-forward twists (set, changed in place, cleared) and targets changed
    in place: the one-call step writes what the Python rows read, bit for bit."""
    frames = _frames(panda)
    twist = rng.standard_normal(6)

    def run(**options):
        cfg = tq.Configuration(panda)
        hand = tq.FrameTask(frames[0], gain=0.4)
        hand.set_target_from_configuration(cfg)
        other = tq.FrameTask(frames[1], orientation_cost=0.0, gain=0.7)
        other.set_target_from_configuration(cfg)
        posture = tq.PostureTask(cost=1e-2)
        stack = (
            tq.Stack([[hand, other], [posture]])
            if method == "lexicographic"
            else (tq.Stack.single([hand, other, posture]))
        )
        solver = tq.Solver(stack, method=method, limits=[tq.VelocityLimit()], **options)
        out = []
        for i in range(8):
            dt = DT if i < 5 else 2 * DT
            if i == 1:
                hand.gain = 0.9
                hand.set_feedforward(twist)
            if i == 2:
                hand.feedforward_twist[:3] *= -2.0  # in place
                other.target.translation[2] += 0.02  # in place
            if i == 3:
                hand.set_feedforward(None)
                other.gain = 0.1
            if i == 6:
                other.set_feedforward(-twist)
            v = solver.solve(cfg, dt)
            out.append(v.copy())
            cfg.integrate_inplace(v, dt)
        return np.array(out), solver

    one, solver = run()
    assert solver._impl.plan is not None and not solver._impl.plan.mixed
    two, other = run(one_call=False)
    assert other._impl.plan is None
    np.testing.assert_array_equal(one, two)


def test_what_users_read_is_current_and_only_computed_when_read(panda, rng, monkeypatch):
    """cfg.data, frame poses, the CoM and last_result at the q the step reached."""
    _, solver, cfg = _track(panda, "lexicographic", rng, steps=4)
    calls = []
    original = pin.computeJointJacobians
    monkeypatch.setattr(pin, "computeJointJacobians", lambda *a: (calls.append(1), original(*a))[1])
    solver.solve(cfg, DT)
    cfg.integrate_inplace(solver.last_velocity, DT)
    assert calls == []  # the fast path computed no kinematics through pin's Python module
    model = panda.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, cfg.q)
    frame = "panda_hand"
    np.testing.assert_allclose(
        cfg.get_transform_frame_to_world(frame).homogeneous,
        data.oMf[model.getFrameId(frame)].homogeneous,
        atol=1e-14,
    )
    assert calls == [1]
    np.testing.assert_allclose(cfg.get_com_in_world(), pin.centerOfMass(model, data, cfg.q))
    result = solver.last_result
    np.testing.assert_array_equal(result.v, solver.last_velocity)
    assert [lv.label for lv in result.levels] == solver.layout.labels
    assert result.backend == kernel.NAME and result.fallback is None


# ------------------------------------------------------- custom tasks mixed in
class _SlowerLimit(tq.VelocityLimit):
    """A custom limit (a subclass: its bounds are its own, so Python computes the box)."""

    def compute_bounds(self, configuration, dt):
        lower, upper = super().compute_bounds(configuration, dt)
        return 0.5 * lower, 0.5 * upper


@pytest.mark.parametrize("method", ["lexicographic", "weighted"])
def test_a_stack_mixing_built_in_and_custom_tasks(panda, method, rng):
    def run(**options):
        cfg = tq.Configuration(panda)
        hand = tq.FrameTask("panda_hand", orientation_cost=0.0)
        hand.set_target_from_configuration(cfg)
        pull = PullTask(
            "panda_link4",
            cfg.get_transform_frame_to_world("panda_link4").translation,
            gain=0.5,
        )
        wall = tq.LinearInequalityTask(
            np.eye(panda.model.nv)[:1], lower=[-0.2], upper=[0.2], name="joint1 rate"
        )
        stack = tq.Stack([[hand, wall], [pull, tq.PostureTask(cost=0.1)]])
        limits = [tq.ConfigurationLimit(), _SlowerLimit()]  # a custom limit: Python's box
        solver = tq.Solver(stack, method=method, limits=limits, **options)
        out = []
        for i in range(5):
            pull.point = pull.point + np.array([0.0, 0.01, 0.005])
            target = hand.target.copy()
            target.translation = target.translation + np.array([0.01, 0.0, 0.0]) * i
            hand.set_target(target)
            v = solver.solve(cfg, DT)
            out.append(v.copy())
            cfg.integrate_inplace(v, DT)
        return np.array(out), solver

    mixed, solver = run()
    plan = solver._impl.plan
    assert plan is not None and plan.mixed
    assert [type(blk.task) for blk in plan.frames] == [tq.FrameTask]
    assert [blk.task.name for blk in solver.layout._blocks] == ["pull"]  # left to Python
    assert not plan.owns_box
    box = solver.last_result.hard.box  # the Python box of that step, with its sources
    assert box is not None and "velocity" in list(box.upper_source)
    from_python, _ = run(one_call=False)
    np.testing.assert_array_equal(mixed, from_python)
    reference, _ = run(solver="daqp")
    # Bounds bind here (the joint-1 rate, the halved velocity limit): two exact QP
    # methods agree to their tolerances, not to rounding.
    np.testing.assert_allclose(mixed, reference, rtol=0, atol=1e-7 * (1 + np.abs(reference).max()))


# --------------------------------------------------------- version binding
def test_a_pinocchio_mismatch_is_refused_at_load(monkeypatch):
    built = step_kernel.BUILT_WITH_PINOCCHIO
    assert built == pin.__version__ and step_kernel.mismatch(built, pin.__version__) == ""
    monkeypatch.setattr(pin, "__version__", "0.0.1")
    module, why, recorded = step_kernel._load()
    assert module is None and recorded == built
    assert why == (
        f"built against Pinocchio {built}, but pin 0.0.1 is installed; reinstall taskqp "
        "(`python -m pip install .`) to rebuild it against this pin"
    )


def test_on_a_mismatch_steps_fall_back_with_the_reason_and_one_warning(panda, rng, monkeypatch):
    expected, _, _ = _track(panda, "lexicographic", rng)
    why = step_kernel.mismatch("0.0.1", pin.__version__)
    monkeypatch.setattr(step_kernel, "_extension", None)
    monkeypatch.setattr(step_kernel, "REASON", why)
    monkeypatch.setattr(step_kernel, "_warned", False)
    assert not step_kernel.available() and step_kernel.reason() == why
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        first, solver, _ = _track(panda, "lexicographic", rng)
        second, other, _ = _track(panda, "weighted", rng)
    ours = [w for w in caught if issubclass(w.category, step_kernel.StepUnavailableWarning)]
    assert len(ours) == 1 and why in str(ours[0].message)
    assert solver._impl.plan is None and other._impl.plan is None
    assert kernel.available()  # today's path: the kernel, called from Python
    np.testing.assert_array_equal(first, expected)
    assert np.abs(second).max() > 0.0


def test_gradient_tasks_on_joint_limit_and_posture_costs_are_compiled(robot, rng):
    cfg = tq.Configuration(robot)
    nv = robot.model.nv
    W = np.diag(rng.uniform(0.5, 2.0, nv))
    gradient = tq.GradientTask(
        [(0.7, tq.JointLimitCost()), (0.3, tq.PostureCost(q_ref=_random_q(robot, rng), W=W))],
        alpha=0.4,
        cost=0.5,
    )
    plain = tq.GradientTask(tq.PostureCost(), alpha=0.2)
    hand = tq.FrameTask(_frames(robot)[0])
    hand.set_target_from_configuration(cfg)
    stack = tq.Stack([[hand], [gradient, plain]])
    solver = tq.Solver(stack, method="weighted")
    for _ in range(3):
        cfg.update(_random_q(robot, rng))
        solver.solve(cfg, DT)
        plan = solver._impl.plan
        assert plan is not None and not plan.mixed
        A_ref, b_ref, _ = level_equality_rows(stack[1], cfg, DT)
        A, b = solver.layout.level(1).weighted
        np.testing.assert_array_equal(A, A_ref)
        np.testing.assert_allclose(b, b_ref, rtol=0, atol=1e-12 * (1 + np.abs(b_ref).max()))
    gradient.alpha = 0.9  # read every step
    solver.solve(cfg, DT)
    _, b_ref, _ = level_equality_rows(stack[1], cfg, DT)
    np.testing.assert_allclose(
        solver.layout.level(1).weighted[1], b_ref, rtol=0, atol=1e-12 * (1 + np.abs(b_ref).max())
    )


@pytest.mark.parametrize("method", ["lexicographic", "weighted"])
def test_built_in_tasks_as_hard_constraints_are_compiled(talos, method, rng):
    """The whole-body set-up: both soles held as hard constraints, a CoM box, a gradient."""
    soles = [tq.FrameTask(f) for f in ("left_sole_link", "right_sole_link")]
    head = tq.FrameTask("torso_2_link", position_cost=0.0, orientation_cost=[1.0, 0.0, 1.0])
    cfg = tq.Configuration(talos)
    for task in [*soles, head]:
        task.set_target_from_configuration(cfg)
    com = cfg.get_com_in_world()
    box = tq.ComBoxTask(com - 0.05, com + 0.05, gain=0.5)
    hand = tq.FrameTask("gripper_left_base_link", gain=0.3)
    hand.set_target_from_configuration(cfg)
    start = hand.target.copy()
    limits = [tq.ConfigurationLimit(), tq.VelocityLimit()]
    stack = tq.Stack(
        [
            [box],
            [hand, tq.GradientTask(tq.JointLimitCost(), alpha=0.1)],
            [tq.PostureTask(cost=1e-2)],
        ]
    )

    def run(**options):
        cfg.update(talos.q0)
        solver = tq.Solver(
            stack, method=method, limits=limits, constraints=[*soles, head], **options
        )
        out = []
        for i in range(5):
            target = start.copy()
            target.translation = start.translation + 0.01 * i * np.array([0.5, 1.0, 1.0])
            hand.set_target(target)
            out.append(solver.solve(cfg, DT).copy())
            if not options:
                plan = solver._impl.plan
                assert plan is not None and not plan.mixed
                assert len(plan.hard_blocks) == 3
                E, d = [], []
                for task in [*soles, head]:
                    rows = task.compute_rows(cfg, DT)
                    E.append(rows.A[rows.cost > 0])
                    d.append(rows.b[rows.cost > 0])
                layout = solver.layout
                np.testing.assert_allclose(layout.E, np.vstack(E), rtol=0, atol=1e-12)
                np.testing.assert_allclose(layout.d, np.concatenate(d), rtol=0, atol=1e-12)
            cfg.integrate_inplace(out[-1], DT)
        return np.array(out)

    one_call = run()
    # Not bit for bit: from Python the constraints' rows are the tasks' own (Pinocchio's
    # Jlog6), where the step writes the same rows as its frame rows (cpp/rows/se3.cpp).
    from_python = run(one_call=False)
    np.testing.assert_allclose(one_call, from_python, rtol=0, atol=1e-12)
    reference = run(solver="daqp")
    np.testing.assert_allclose(
        one_call, reference, rtol=0, atol=1e-7 * (1 + np.abs(reference).max())
    )


def test_the_steps_measure_of_the_hard_rows_is_pythons(talos):
    """The cascade's one-call step measures the hard rows at its answer (cpp/step/hard_check)
    as :func:`taskqp.problem.hard.unit_violation` does: a holding set and a conflicting one."""
    from taskqp.problem.hard import unit_violation

    cfg = tq.Configuration(talos)
    sole = tq.FrameTask("left_sole_link")
    other = tq.FrameTask("left_sole_link", name="the same sole elsewhere")
    for task in (sole, other):
        task.set_target_from_configuration(cfg)
    moved = other.target.copy()
    moved.translation = moved.translation + np.array([0.0, 0.0, 0.05])
    other.set_target(moved)
    com = cfg.get_com_in_world()
    box = tq.ComBoxTask(com - 0.05, com + 0.05, gain=0.5)
    posture = tq.Stack([[tq.PostureTask(cost=1e-2)]])
    measured = []
    for constraints in ([sole, box], [sole, other]):
        cfg.update(talos.q0)
        solver = tq.Solver(posture, method="lexicographic", constraints=constraints)
        with contextlib.suppress(tq.exceptions.InfeasibleError):  # the conflicting set
            solver.solve(cfg, DT)
        impl = solver._impl
        assert impl.plan is not None
        outcome = impl.plan.step.solve()
        layout = solver.layout
        v = impl._v
        expected = max(
            unit_violation(layout.E, layout.d, layout.d, v),
            unit_violation(layout.C, layout.l, layout.u, v),
        )
        assert len(outcome) == 5
        assert outcome[4] == pytest.approx(expected, rel=1e-12, abs=1e-15)
        measured.append(outcome[4])
    assert measured[0] <= 1e-9 < measured[1]


def test_the_kernels_copy_of_a_model_lives_as_long_as_the_model(panda):
    import gc

    model = panda.model.copy()
    twin = step_kernel.robot_of(model)
    assert step_kernel.robot_of(model) is twin  # made once per model
    key = id(model)
    assert key in step_kernel._ROBOTS
    del model
    gc.collect()
    assert key not in step_kernel._ROBOTS


@pytest.mark.parametrize("inequality", [False, True])
def test_a_row_made_non_finite_in_place_is_named_as_the_python_path_names_it(panda, inequality):
    """The step finds the bad row; the Python fill then raises the task's own error."""
    cfg = tq.Configuration(panda)
    nv = panda.model.nv
    if inequality:
        task = tq.LinearInequalityTask(np.eye(nv)[:2], lower=-1.0, upper=1.0, name="rates")
    else:
        task = tq.LinearTask(np.eye(nv)[:2], np.zeros(2), name="rates")
    solver = tq.Solver(tq.Stack([[task], [tq.PostureTask(cost=0.1)]]))
    solver.solve(cfg, DT)
    assert solver._impl.plan is not None and not solver._impl.plan.mixed
    task.A[0, 0] = np.nan  # behind the task's back: set_rows would have refused it
    with pytest.raises(tq.exceptions.NonFiniteError, match="rates"):
        solver.solve(cfg, DT)
