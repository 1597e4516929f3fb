"""The projection in C++ (``taskqp._step.Projection``) against the Python reference.

Each solve's projection is run twice on the same inputs (the configuration, the
solve's velocity, the hard rows and the velocity box): by the solver's projector,
which takes the C++ path, and by a twin that always takes the Python one. The
corrected velocities agree to 1e-9 and the reports field by field, over Talos hand
jumps (soles hard), a fixed-base Panda, a hard CoM and steps where the box binds.
"""

from __future__ import annotations

import numpy as np
import pytest
from _talos_contacts import DT, talos_contacts

import taskqp as tq
from taskqp.kernel import step as step_kernel
from taskqp.problem.projection import ConstraintProjector

pytestmark = pytest.mark.skipif(
    not step_kernel.available(), reason=f"no one-call step: {step_kernel.reason()}"
)


def _paired(solver):
    """Run every projection of ``solver`` in Python too; the list of both outcomes."""
    projector = solver._projector
    twin = ConstraintProjector(projector.settings, projector.eps)
    twin.compiled = False
    pairs = []
    own = projector.correct

    def correct(cfg, v, dt, blocks, lower, upper, held=None):
        reference = twin.correct(cfg, v.copy(), dt, blocks, lower.copy(), upper.copy(), held)
        assert not twin.last_compiled
        out = own(cfg, v, dt, blocks, lower, upper, held)
        pairs.append(
            (out.copy(), projector.report, reference.copy(), twin.report, projector.last_compiled)
        )
        return out

    projector.correct = correct
    return pairs


#: Velocities (m/s, rad/s) of the two paths agree to this where no bound stopped the
#: correction: the same floating-point operations but for BLAS's and Eigen's orders.
FREE = 1e-12
#: ... and to this where the box's least squares did (its Hessian JᵀJ + 1e-12 I has 26
#: eigenvalues of 1e-12 on Talos): the Python reference itself moves by 2-6e-9 m/s
#: when that Hessian is perturbed by one rounding error per entry (1e-11 rad per step).
BOXED = 1e-8


def _same(pairs):
    """Every pair agrees; returns the C++ reports."""
    reports = []
    for v, report, v_ref, ref, compiled in pairs:
        assert compiled, "the C++ projection was not used"
        tol = BOXED if ref.limited else FREE
        np.testing.assert_allclose(v, v_ref, rtol=0, atol=tol)
        assert report.iterations == ref.iterations, (report, ref)
        assert report.converged == ref.converged
        assert report.limited == ref.limited
        assert report.tasks == ref.tasks
        assert report.skipped == ref.skipped
        for name in ("initial_position_residual", "initial_orientation_residual"):
            assert getattr(report, name) == pytest.approx(getattr(ref, name), rel=1e-9, abs=1e-14)
        # Left within the tolerance: rounding of q (1e-16) shows there, not a relative figure.
        for name in ("position_residual", "orientation_residual"):
            assert getattr(report, name) == pytest.approx(getattr(ref, name), rel=1e-6, abs=1e-13)
        assert (report.correction is None) == (ref.correction is None)
        if report.correction is not None:
            np.testing.assert_allclose(report.correction, ref.correction, rtol=0, atol=tol)
        reports.append(report)
    return reports


def _talos(talos, gain, com_hard=False, limits=None, extra=()):
    made = talos_contacts(talos, gain, com_hard, limits, extra)
    return made.cfg, made.solver, made.hand, made.home


def _jumps(cfg, solver, hand, home, steps, hold=6, seed=0):
    rng = np.random.default_rng(seed)
    for k in range(steps):
        if k % hold == 0:
            d = rng.normal(size=3)
            target = home.copy()
            target.translation = home.translation + 0.2 * d / np.linalg.norm(d)
            hand.set_target(target)
        cfg.integrate_inplace(solver.solve(cfg, DT), DT)


@pytest.mark.parametrize("gain", [0.3, 1.0])
def test_talos_hand_jumps(talos, gain):
    cfg, solver, hand, home = _talos(talos, gain)
    pairs = _paired(solver)
    _jumps(cfg, solver, hand, home, 24)
    reports = _same(pairs)
    assert sum(r.iterations > 0 for r in reports) >= 6  # corrections, not only checks


def test_box_binds(talos):
    """Jumps at gain 1 saturate joint velocities: the box QP path, in both."""
    cfg, solver, hand, home = _talos(talos, 1.0)
    pairs = _paired(solver)
    _jumps(cfg, solver, hand, home, 12, hold=12)
    reports = _same(pairs)
    assert any(r.limited for r in reports), "no step where the box bound the correction"


def test_com_hard(talos):
    cfg, solver, hand, home = _talos(talos, 1.0, com_hard=True)
    pairs = _paired(solver)
    _jumps(cfg, solver, hand, home, 12)
    reports = _same(pairs)
    assert all("com" in r.tasks for r in reports)
    assert any(r.iterations for r in reports)


def test_panda_fixed_base_with_a_target_to_move_to(panda):
    """A hard hand (gain 0.5: its rows ask for half its error, the row-target path)."""
    cfg = tq.Configuration(panda)
    hand = tq.FrameTask("panda_hand", gain=0.5)
    target = cfg.get_transform_frame_to_world("panda_hand")
    target.translation = target.translation + np.array([0.0, 0.0, 0.002])
    hand.set_target(target)
    posture = tq.PostureTask(gain=1.0)
    q = cfg.q.copy()
    q[:7] += 0.8
    posture.set_target(q)
    solver = tq.Solver(
        [[posture]], constraints=[hand], limits=[tq.ConfigurationLimit(), tq.VelocityLimit()]
    )
    pairs = _paired(solver)
    for _ in range(10):
        cfg.integrate_inplace(solver.solve(cfg, DT), DT)
    reports = _same(pairs)
    assert any(r.iterations for r in reports)


def test_python_path_where_cpp_cannot(talos):
    """A ComTask subclass (its error may differ) keeps the whole projection in Python."""

    class MyCom(tq.ComTask):
        pass

    com = MyCom(name="mine")
    com.set_target_from_configuration(tq.Configuration(talos))
    cfg, solver, hand, home = _talos(talos, 1.0, extra=[com])
    hand.set_target(home)
    v = solver.solve(cfg, DT)
    assert not solver._projector.last_compiled
    assert solver._projector._rows.compiled is None
    assert np.all(np.isfinite(v))
