"""Weighted QP: equals weighted least squares when nothing is active; holds limits."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import taskqp as tq

EXACT = ["daqp", "quadprog"]
ALL = [*EXACT, "proxqp", "osqp"]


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
