"""The trusted entry of the backends: same answers and same verdicts, fewer checks.

``Backend.solve(..., trusted=True)`` skips the input validation that the
formulations have already done, and the daqp backend refreshes the arrays of
a slot in place. These tests hold both to the untrusted path: the optimum
must be the KKT-certified one of ``test_backends.random_qp`` (checked by
``kkt_residual``, independent of every solver), a warm slot fed different data
of the same dimensions must give what a fresh backend gives, and infeasible
QPs must still raise.
"""

from __future__ import annotations

import numpy as np
import pytest
from _backends import EXACT, FIRST_ORDER
from test_backends import kkt_residual, random_qp

import taskqp as tq
from taskqp.backends import QP, get_backend
from taskqp.backends.checks import constraint_violation
from taskqp.backends.qp import prepare
from taskqp.exceptions import InfeasibleError, SolverError

NAMES = [*EXACT, *FIRST_ORDER]


@pytest.mark.parametrize("name", NAMES)
def test_trusted_solve_is_the_certified_optimum_in_a_warm_slot(name: str) -> None:
    rng = np.random.default_rng(11)
    trusted = get_backend(name)
    exact = trusted.exact
    for _ in range(12):
        qp = random_qp(rng, n=7, m_eq=2, m_in=5)
        x = trusted.solve(qp, slot="level", trusted=True)  # same slot, new data each time
        x_fresh = get_backend(name).solve(qp)
        np.testing.assert_allclose(x, x_fresh, atol=1e-9 if exact else 1e-6)
        worst, where = constraint_violation(prepare(qp, "check"), x)
        assert worst <= 1e-7, where
        assert kkt_residual(qp, x) <= (1e-6 if exact else 1e-4)


def test_daqp_slot_refresh_covers_every_block() -> None:
    """Bounds only, equalities only, inequalities only, all three: slots keep their layout."""
    rng = np.random.default_rng(3)
    backend = get_backend("daqp")
    for _ in range(6):
        full = random_qp(rng, n=6, m_eq=2, m_in=3)
        variants = {
            "box": QP(full.H, full.g, lb=full.lb, ub=full.ub),
            "eq": QP(full.H, full.g, full.A_eq, full.b_eq),
            "ineq": QP(full.H, full.g, C=full.C, l=full.l, u=full.u),
            "all": full,
        }
        for slot, qp in variants.items():
            x = backend.solve(qp, slot=slot, trusted=True)
            np.testing.assert_allclose(x, get_backend("daqp").solve(qp), atol=1e-10)
            assert kkt_residual(qp, x) <= 1e-6


@pytest.mark.parametrize("name", NAMES)
def test_trusted_solve_still_refuses_crossed_bounds_with_the_same_message(name: str) -> None:
    H = np.eye(2)
    qp = QP(H, np.zeros(2), C=np.array([[1.0, 1.0]]), l=np.array([1.0]), u=np.array([0.0]))
    messages = []
    for trusted in (False, True):
        with pytest.raises(InfeasibleError, match="inequality row 0") as info:
            get_backend(name).solve(qp, level=2, trusted=trusted)
        messages.append(str(info.value))
    assert messages[0] == messages[1]
    box = QP(H, np.zeros(2), lb=np.array([0.0, 2.0]), ub=np.array([1.0, 1.0]))
    with pytest.raises(InfeasibleError, match="bound on variable 1"):
        get_backend(name).solve(box, trusted=True)


@pytest.mark.parametrize("name", NAMES)
def test_trusted_solve_raises_on_infeasible_rows(name: str) -> None:
    # x0 + x1 >= 1 with both variables boxed in [0, 0.25]: no point, no crossed side.
    qp = QP(
        np.eye(2),
        np.zeros(2),
        C=np.array([[1.0, 1.0]]),
        l=np.array([1.0]),
        u=np.array([np.inf]),
        lb=np.zeros(2),
        ub=np.full(2, 0.25),
    )
    with pytest.raises(SolverError):
        get_backend(name).solve(qp, slot=0, level=1, trusted=True)


def test_formulation_answers_unchanged_by_the_trusted_daqp_path() -> None:
    """A lexicographic stack on a planar chain: trusted and untrusted QPs agree."""
    robot = tq.Robot.planar(n_links=6)
    cfg = tq.Configuration(robot, np.linspace(0.3, -0.2, 6))
    backend = get_backend("daqp")
    plain = get_backend("daqp")
    calls = []
    solve = backend.solve

    def spy(qp, slot=0, level=None, trusted=False):
        calls.append((qp, slot, level))
        x = solve(qp, slot=slot, level=level, trusted=True)
        np.testing.assert_allclose(x, plain.solve(qp, slot=slot, level=level), atol=1e-12)
        return x

    backend.solve = spy
    task = tq.FrameTask("end_effector", position_cost=1.0, orientation_cost=0.0)
    task.set_target_from_configuration(cfg)
    target = task.target.copy()
    target.translation = target.translation + np.array([2.0, -1.0, 0.0])
    task.set_target(target)
    posture = tq.PostureTask(cost=1e-2)
    solver = tq.Solver(
        [[task], [posture]],
        method="lexicographic",
        solver=backend,
        limits=[tq.ConfigurationLimit(), tq.VelocityLimit(v_max=np.full(6, 1.0))],
    )
    for _ in range(20):
        cfg.integrate_inplace(solver.solve(cfg, 0.01), 0.01)
    assert calls, "the velocity limit should have made some level QP necessary"
