"""Weighted QP: equals weighted least squares when nothing is active; holds limits."""

from __future__ import annotations

import numpy as np
import pytest
from _backends import EXACT, FIRST_ORDER
from hypothesis import given
from hypothesis import strategies as st

import taskqp as tq

ALL = [*EXACT, *FIRST_ORDER]


def wls(tasks, nv, lam):
    A = np.vstack([t.A * np.broadcast_to(t.cost, (t.A.shape[0],))[:, None] for t in tasks])
    b = np.concatenate([t.b * np.broadcast_to(t.cost, (t.A.shape[0],)) for t in tasks])
    return np.linalg.solve(A.T @ A + lam * np.eye(nv), A.T @ b)


@given(seed=st.integers(0, 10_000), nv=st.integers(2, 10), m=st.integers(1, 12))
def test_equals_weighted_least_squares(seed, nv, m):
    rng = np.random.default_rng(seed)
    tasks = [
        tq.LinearTask(
            rng.standard_normal((m, nv)), rng.standard_normal(m), cost=rng.uniform(0.2, 3.0)
        ),
        tq.LinearTask(np.eye(nv), np.zeros(nv), cost=0.1),
    ]
    ref = wls(tasks, nv, 1e-3)
    for solver in EXACT:
        v = tq.solve(
            tq.Stack([tasks]),
            np.zeros(nv),
            0.01,
            method="weighted",
            solver=solver,
            damping=1e-3,
            fast_path=False,
        )
        np.testing.assert_allclose(v, ref, atol=1e-8 * (1 + np.abs(ref).max()))


@pytest.mark.parametrize("solver", ALL)
def test_limits_hold_when_active(solver):
    rng = np.random.default_rng(4)
    nv = 6
    task = tq.LinearTask(rng.standard_normal((4, nv)), 5 * rng.standard_normal(4))
    v_max = np.full(nv, 0.3)
    v = tq.solve(
        tq.Stack([[task, tq.DampingTask(0.1)]]),
        np.zeros(nv),
        0.01,
        method="weighted",
        solver=solver,
        limits=[tq.VelocityLimit(v_max=v_max)],
    )
    tol = 1e-9 if solver in EXACT else 1e-5
    assert np.all(np.abs(v) <= v_max + tol)
    assert np.isclose(np.abs(v).max(), 0.3, atol=1e-6)


def test_closed_form_skipped_after_active_steps_gives_the_same_velocities():
    """The shortcut is retried only after a free answer; every answer equals the QP's.

    A target that moves far then comes back presses the velocity limits for a
    while and then frees them again: the solver with the shortcut must match
    the one that always solves the QP, and use the shortcut again once free.
    """
    rng = np.random.default_rng(11)
    nv = 7
    J = rng.standard_normal((3, nv))
    limits = [tq.VelocityLimit(v_max=np.full(nv, 0.4))]
    task = tq.LinearTask(J, np.zeros(3))
    stack = tq.Stack([[task, tq.DampingTask(0.05)]])
    quick = tq.Solver(stack, method="weighted", solver="daqp", limits=limits)
    always = tq.Solver(stack, method="weighted", solver="daqp", limits=limits, fast_path=False)
    used_qp = []
    for k in range(60):
        amplitude = 40.0 if 10 <= k < 30 else 0.05
        task.set_rows(J, amplitude * np.sin(0.3 * k + np.arange(3)))
        v = quick.solve(np.zeros(nv), 0.01)
        np.testing.assert_allclose(v, always.solve(np.zeros(nv), 0.01), atol=1e-9)
        used_qp.append(quick.last_result.qp_calls)
    assert all(used_qp[10:30])  # pressed on the limits
    assert not any(used_qp[32:])  # free again: back to the closed form
