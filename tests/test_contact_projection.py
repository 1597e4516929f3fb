"""The position-level projection onto hard frame and CoM constraints (``project_constraints``).

Every drift here is measured by forward kinematics on the configuration the
returned velocity reaches (``cfg.integrate_inplace``), independently of the
projection's own report; and every "held" case is paired with the same run
without the projection, where the drift must be there.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from _talos_contacts import DT, SOLES, talos_contacts

import taskqp as tq
from taskqp.cli.reporting import held_to_tolerance, summary_rows
from taskqp.exceptions import InvalidInputError, UnsupportedError
from taskqp.linalg import truncated_pinv
from taskqp.problem.projection import MinimumNorm

ROOT = Path(__file__).resolve().parent.parent
#: The target: a hard constraint within this of its target after every step (m, rad).
HELD = 1e-6


def _talos_hand_jump(talos, gain, reach, project, com_hard=False, limits=None, **options):
    """Talos, soles hard (and the CoM, with ``com_hard``), the hand sent ``reach`` m ahead."""
    made = talos_contacts(talos, gain, com_hard, limits, project_constraints=project, **options)
    target = made.home.copy()
    target.translation = target.translation + np.array([reach, 0.0, 0.0])
    made.hand.set_target(target)
    return made.cfg, made.solver, made.soles, made.com


def _drift(cfg, start):
    """Largest distance (m) and angle (rad) of the soles from their start poses."""
    worst_m = worst_rad = 0.0
    for frame, pose in zip(SOLES, start, strict=True):
        now = cfg.get_transform_frame_to_world(frame)
        worst_m = max(worst_m, float(np.linalg.norm(now.translation - pose.translation)))
        worst_rad = max(worst_rad, float(np.linalg.norm(pin.log3(pose.rotation.T @ now.rotation))))
    return worst_m, worst_rad


@pytest.mark.parametrize("gain", [0.3, 1.0])
@pytest.mark.parametrize("reach", [0.1, 0.2])
def test_soles_held_after_big_hand_steps(talos, gain, reach):
    drifts = {}
    for project in (False, True):
        cfg, solver, _, _ = _talos_hand_jump(talos, gain, reach, project)
        start = [cfg.get_transform_frame_to_world(f) for f in SOLES]
        per_step = []
        for _ in range(8):
            cfg.integrate_inplace(solver.solve(cfg, DT), DT)
            per_step.append(_drift(cfg, start))
        drifts[project] = np.array(per_step)
    # Without the projection the first step moves the soles by tens of micrometres
    # or more (1e-4 m at 10 cm, gain 0.3): the velocity-level rows are a linearisation.
    assert drifts[False][0, 0] > 2e-5, drifts[False][0]
    # With it, every step ends within a micrometre and a microradian of the start.
    assert np.all(drifts[True] <= HELD), drifts[True].max(axis=0)


@pytest.mark.parametrize(
    ("method", "backend"), [("weighted", None), ("lexicographic", "daqp"), ("weighted", "daqp")]
)
def test_every_formulation_is_projected(talos, method, backend):
    """The projection sits after any formulation's solve: the Python ones and the weighted QP."""
    cfg, solver, _, _ = _talos_hand_jump(talos, 1.0, 0.2, True, method=method, solver=backend)
    start = [cfg.get_transform_frame_to_world(f) for f in SOLES]
    for _ in range(3):
        cfg.integrate_inplace(solver.solve(cfg, DT), DT)
        assert max(_drift(cfg, start)) <= HELD
    assert solver.last_result.projection is not None


def test_report_matches_forward_kinematics(talos):
    cfg, solver, soles, _ = _talos_hand_jump(talos, 1.0, 0.2, True)
    q0 = cfg.q.copy()
    v = solver.solve(cfg, DT)
    report = solver.last_result.projection
    assert report.iterations >= 1 and report.converged and report.skipped is None
    assert report.tasks == list(SOLES)
    # The velocity returned is the solve's own plus the correction.
    np.testing.assert_allclose(v, solver.last_result.v + report.correction, rtol=0, atol=1e-12)

    def worst(q):
        at = tq.Configuration(talos, q)
        errors = [sole.compute_error(at) for sole in soles]
        return max(np.linalg.norm(e[:3]) for e in errors), max(
            np.linalg.norm(e[3:]) for e in errors
        )

    # What the solve alone would have reached, and what the corrected velocity reaches.
    before = worst(pin.integrate(talos.model, q0, solver.last_result.v * DT))
    after = worst(pin.integrate(talos.model, q0, v * DT))
    assert report.initial_position_residual == pytest.approx(before[0], rel=1e-9)
    assert report.initial_orientation_residual == pytest.approx(before[1], rel=1e-9)
    assert report.position_residual == pytest.approx(after[0], rel=1e-6, abs=1e-14)
    assert report.orientation_residual == pytest.approx(after[1], rel=1e-6, abs=1e-14)
    assert before[0] > 1e-4 and max(after) <= tq.ConstraintProjection().tolerance


def test_velocity_unchanged_when_the_constraint_is_met(talos):
    """A step that already ends on the soles: the projection returns the solve's velocity."""
    runs = [_talos_hand_jump(talos, 0.3, 1e-4, project) for project in (False, True)]
    v_off, v_on = (solver.solve(cfg, DT) for cfg, solver, _, _ in runs)
    report = runs[1][1].last_result.projection
    assert report.iterations == 0 and report.correction is None
    assert report.initial_position_residual <= tq.ConstraintProjection().tolerance
    assert np.max(np.abs(v_on - v_off)) <= 1e-12
    assert np.max(np.abs(v_on)) > 1e-4  # the hand does move


def test_fixed_base_panda(panda):
    """A hard hand position on a fixed base, the posture pulled far: held, and not without."""
    worst = {}
    for project in (False, True):
        cfg = tq.Configuration(panda)
        hand = tq.FrameTask("panda_hand", orientation_cost=0.0)
        hand.set_target_from_configuration(cfg)
        start = hand.target.translation.copy()
        posture = tq.PostureTask(gain=1.0)
        q = cfg.q.copy()
        q[:7] += 0.8
        posture.set_target(q)
        solver = tq.Solver(
            [[posture]],
            constraints=[hand],
            limits=[tq.ConfigurationLimit(), tq.VelocityLimit()],
            project_constraints=project,
        )
        moved = []
        for _ in range(10):
            cfg.integrate_inplace(solver.solve(cfg, DT), DT)
            moved.append(
                np.linalg.norm(cfg.get_transform_frame_to_world("panda_hand").translation - start)
            )
        worst[project] = max(moved)
    assert worst[False] > 2e-5
    assert worst[True] <= HELD


def test_com_hard_constraint(talos):
    """The CoM as a hard constraint beside the soles (its own Jacobian, not the frame batch)."""
    worst = {}
    for project in (False, True):
        cfg, solver, _, com = _talos_hand_jump(talos, 1.0, 0.2, project, com_hard=True)
        start = [cfg.get_transform_frame_to_world(f) for f in SOLES]
        com_drift, sole_drift = [], []
        for _ in range(8):
            cfg.integrate_inplace(solver.solve(cfg, DT), DT)
            com_drift.append(np.linalg.norm(cfg.get_com_in_world() - com.target))
            sole_drift.append(max(_drift(cfg, start)))
        worst[project] = (max(com_drift), max(sole_drift))
        if project:
            assert "com" in solver.last_result.projection.tasks
    assert worst[False][0] > 2e-5
    assert max(worst[True]) <= HELD


def test_velocity_limits_kept_where_the_correction_would_cross_them(talos):
    """Hand jumps that saturate joint velocities: the correction stays inside the box.

    At a step where the projection reports joints it held at their bounds, the
    unbounded minimum-norm correction (worked out here with ``truncated_pinv``
    at the configuration the solve reached) would have crossed the box.
    """
    cfg, solver, soles, _ = _talos_hand_jump(talos, 1.0, 0.2, True)
    v_max = talos.model.velocityLimit
    lower, upper = talos.model.lowerPositionLimit, talos.model.upperPositionLimit
    joints = [j for j in talos.model.joints[1:] if j.nq == 1 and j.nv == 1]
    one_dof = np.array([j.idx_v for j in joints])
    idx_q = np.array([j.idx_q for j in joints])
    crossing_seen = False
    for _ in range(6):
        q0 = cfg.q.copy()
        v = solver.solve(cfg, DT)
        report = solver.last_result.projection
        # No further past a velocity limit than the solve's own answer (its backend's
        # rounding, about 1e-9): the correction adds nothing outside the box.
        own = np.maximum(np.abs(solver.last_result.v[one_dof]) - v_max[one_dof], 0.0)
        assert np.all(np.abs(v[one_dof]) - v_max[one_dof] <= own + 1e-12)
        if report.limited:
            v_qp = solver.last_result.v
            at = tq.Configuration(talos, pin.integrate(talos.model, q0, v_qp * DT))
            J = np.vstack([sole.compute_jacobian(at) for sole in soles])
            r = np.concatenate([sole.compute_error(at) for sole in soles])
            free = v_qp - truncated_pinv(J) @ r / DT
            crossing_seen |= bool(np.any(np.abs(free[one_dof]) > v_max[one_dof] + 1e-9))
            assert report.converged, report
        # Nor further past a position limit than the solve's own step would go.
        reached = pin.integrate(talos.model, q0, solver.last_result.v * DT)
        cfg.integrate_inplace(v, DT)
        q = cfg.q
        past = np.maximum(q[idx_q] - upper[idx_q], lower[idx_q] - q[idx_q])
        own = np.maximum(reached[idx_q] - upper[idx_q], lower[idx_q] - reached[idx_q])
        assert np.all(past <= np.maximum(own, 0.0) + 1e-12)
    assert crossing_seen, "no step had a correction that the box had to stop"


def test_project_keeps_a_position_limit(panda):
    """``Solver.project``: a joint on its limit that the free correction would push past."""
    cfg = tq.Configuration(panda)
    hand = tq.FrameTask("panda_hand")
    hand.set_target_from_configuration(cfg)
    q = cfg.q.copy()
    q[:7] += np.array([0.02, -0.015, 0.01, 0.02, -0.01, 0.015, 0.01])
    # The minimum-norm correction from q, worked out independently: put the joint it
    # moves most upwards exactly on an upper limit.
    at = tq.Configuration(panda, q)
    dq = -truncated_pinv(hand.compute_jacobian(at)) @ hand.compute_error(at)
    j = int(np.argmax(dq[:7]))
    assert dq[j] > 1e-4
    q_max = panda.model.upperPositionLimit.copy()
    q_max[j] = q[j]
    limit = tq.ConfigurationLimit(q_min=panda.model.lowerPositionLimit, q_max=q_max)
    free, held = tq.Configuration(panda, q), tq.Configuration(panda, q)
    tq.Solver([[tq.PostureTask()]], constraints=[hand]).project(free)
    report = tq.Solver([[tq.PostureTask()]], constraints=[hand], limits=[limit]).project(held)
    assert free.q[j] > q_max[j] + 1e-5  # without the limit the correction crosses it
    assert held.q[j] <= q_max[j] + 1e-15
    assert any(name.startswith(panda.model.names[j + 1]) for name in report.limited), report
    assert report.converged and report.residual <= tq.ConstraintProjection().tolerance
    error = hand.compute_error(held)
    assert np.linalg.norm(error[:3]) <= 1e-7 and np.linalg.norm(error[3:]) <= 1e-7


def test_project_brings_a_moved_configuration_back(talos):
    cfg, solver, soles, _ = _talos_hand_jump(talos, 0.3, 0.1, True)
    q = cfg.q.copy()
    q[7:] += 0.01  # every joint moved: the soles are off by millimetres
    cfg.update(q)
    assert max(np.linalg.norm(s.compute_error(cfg)) for s in soles) > 1e-3
    report = solver.project(cfg)
    assert report.iterations >= 1 and report.converged
    assert max(np.linalg.norm(s.compute_error(cfg)) for s in soles) <= 2e-7


def test_softened_constraints_are_not_projected(panda):
    """Contradictory hard constraints made soft (on_infeasible="soften"): nothing to project on."""
    cfg = tq.Configuration(panda)
    hand = tq.FrameTask("panda_hand", name="hand")
    hand.set_target_from_configuration(cfg)
    flange = tq.FrameTask("panda_link8", name="flange")
    target = cfg.get_transform_frame_to_world("panda_link8")
    target.translation = target.translation + np.array([0.01, 0.0, 0.0])
    flange.set_target(target)
    runs = {}
    for project in (False, True):
        solver = tq.Solver(
            [[tq.PostureTask()]],
            constraints=[hand, flange],
            on_infeasible="soften",
            project_constraints=project,
        )
        runs[project] = (solver.solve(cfg, DT), solver.last_result.projection)
    v_on, report = runs[True]
    assert report.skipped is not None and "soften" in report.skipped
    np.testing.assert_array_equal(v_on, runs[False][0])


def test_minimum_norm_is_the_truncated_pinv():
    rng = np.random.default_rng(3)
    for shape in [(12, 38), (3, 7), (6, 6)]:
        J = rng.standard_normal(shape)
        r = rng.standard_normal(shape[0])
        solve = MinimumNorm(J)
        assert solve.factor is not None  # the Cholesky route
        np.testing.assert_allclose(solve(r), -truncated_pinv(J) @ r, rtol=0, atol=1e-12)
    # Rank-deficient, and a singular value just below eps: the SVD route, same answer.
    deficient = rng.standard_normal((12, 38))
    deficient[5] = deficient[4]
    U, S, Vt = np.linalg.svd(rng.standard_normal((6, 10)), full_matrices=False)
    near = U @ np.diag(np.r_[S[:-1], 0.9e-4]) @ Vt
    for J in (deficient, near):
        r = rng.standard_normal(J.shape[0])
        solve = MinimumNorm(J)
        assert solve.factor is None
        np.testing.assert_allclose(solve(r), -truncated_pinv(J) @ r, rtol=0, atol=1e-12)


def test_bad_settings():
    with pytest.raises(InvalidInputError, match="project_constraints"):
        tq.Solver([[tq.PostureTask()]], project_constraints="yes")
    with pytest.raises(InvalidInputError, match="tolerance"):
        tq.ConstraintProjection(tolerance=0.0)
    with pytest.raises(InvalidInputError, match="max_iterations"):
        tq.ConstraintProjection(max_iterations=0)
    solver = tq.Solver([[tq.LinearTask(np.eye(3), np.ones(3))]])
    with pytest.raises(UnsupportedError, match="Configuration"):
        solver.project(np.zeros(3))


def test_no_projector_without_frame_or_com_constraints(panda):
    cfg = tq.Configuration(panda)
    solver = tq.Solver([[tq.PostureTask()]], limits=[tq.VelocityLimit()])
    solver.solve(cfg, DT)
    assert solver.last_result.projection is None
    assert solver.project(cfg) is None


def test_held_to_tolerance():
    assert held_to_tolerance(np.array([1e-9, 5e-7, 1e-7]), 1e-6)
    assert held_to_tolerance(np.array([3e-6, 8e-7, 1e-7]), 1e-6)  # starts off, gets there
    assert not held_to_tolerance(np.array([1e-9, 2e-6, 1e-9]), 1e-6)
    assert not held_to_tolerance(np.array([3e-6, 2e-6]), 1e-6)  # never there


def test_self_collision_scenario_check():
    """``--check``'s verdict on the hard soles: met with the projection, not without it."""
    verdicts = {}
    for project in (False, True):
        scenario = tq.load_scenario(str(ROOT / "tasks" / "talos_self_collision.py"))
        scenario.options["project_constraints"] = project
        result = tq.run_scenario(scenario, steps=250)
        rows = [r for r in summary_rows(result) if r.label.startswith("hard") and r.ok is not None]
        assert len(rows) == 4  # two soles, position and orientation
        verdicts[project] = [r.ok for r in rows]
        soles = [
            i
            for i, c in enumerate(result.channels)
            if c.level == 0 and c.quantity in ("position", "orientation")
        ]
        worst = float(result.errors[:, soles].max())
        if project:
            assert worst <= HELD
        else:
            assert worst > 1e-4
    assert all(verdicts[True]) and not all(verdicts[False])


def test_frame_batch_and_task_methods_agree(talos, monkeypatch):
    """The kernel's frame batch and the tasks' own methods (the path of CoM, relative-frame
    tasks, and of every task without a built kernel) give the same correction."""
    import taskqp.problem.projection as projection

    runs = {}
    for batched in (True, False):
        if not batched:
            monkeypatch.setattr(projection, "batchable", lambda task, cfg: False)
        cfg, solver, _, _ = _talos_hand_jump(talos, 1.0, 0.1, True)
        # Both in Python (tests/test_projection_compiled.py holds the C++ path to it).
        solver._projector.compiled = False
        v = solver.solve(cfg, DT)
        assert solver._projector._rows.frames_only is batched
        runs[batched] = (v, solver.last_result.projection)
    (v_batch, batch), (v_tasks, tasks) = runs[True], runs[False]
    assert batch.iterations >= 1 and batch.iterations == tasks.iterations
    assert batch.initial_position_residual == pytest.approx(
        tasks.initial_position_residual, rel=1e-9
    )
    # The two routes' Jacobians differ by rounding (1e-16), and 20 joints bind, so the
    # correction is a box QP whose Hessian JᵀJ + eps²·I has a condition number near 1e9
    # here: the corrections may differ by cond·ε·|δq| ≈ 1e-8 of their size (0.25 rad/s),
    # and no more. A real disagreement of the two routes would be of the correction's order.
    assert batch.correction is not None and tasks.correction is not None
    size = float(np.linalg.norm(tasks.correction))
    assert size > 1e-2  # the step was corrected, so the comparison says something
    assert np.linalg.norm(batch.correction - tasks.correction) <= 1e-6 * size
    np.testing.assert_allclose(v_batch - batch.correction, v_tasks - tasks.correction, rtol=1e-12)
