"""At and near singular configurations every formulation returns bounded velocities.

Singular configurations: a stretched planar 3-link arm (the radial direction
is lost) and a UR5 with its wrist axes aligned (``wrist_2 = 0``) or its elbow
stretched (``elbow = 0``). The target asks for motion in every direction,
including the lost one.

What ``eps`` and damping do, and what is checked here:

- **Truncation** (``eps``): singular values ``σ ≤ eps`` are not inverted, so
  ``‖v‖ ≤ ‖b‖ / eps`` for one level; the lost direction's error is left alone
  (not chased with a huge velocity). A larger ``eps`` drops more directions:
  ``‖v‖`` is non-increasing in ``eps``. Below the smallest σ the law is the
  exact minimum-norm least-squares solution, whose ``‖v‖ ~ ‖b‖/σ_min`` blows up
  as the configuration approaches the singularity.
- **Damping** λ of the closed form inverts σ as ``σ/(σ² + λ²) ≤ 1/(2λ)``:
  ``‖v‖ ≤ ‖b‖ / (2λ)`` at any configuration, singular or not.
- **Damping** λ of the weighted QP is the ``½ λ‖v‖²`` regulariser: σ becomes
  ``σ/(σ² + λ) ≤ 1/(2√λ)``, so ``‖v‖ ≤ ‖b‖ / (2√λ)``.
- The lexicographic QP truncates at the same ``eps`` as the closed form and
  equals it when nothing is active, with every backend solving the levels.
"""

from __future__ import annotations

import itertools

import numpy as np
import pinocchio as pin
import pytest
from _backends import EXACT, FIRST_ORDER

import taskqp as tq
from taskqp.limits import ConfigurationLimit, VelocityLimit

DT = 0.01
BACKENDS = [*EXACT, *FIRST_ORDER]
UR5_REGULAR = np.array([0.3, -1.2, 1.5, -1.0, 1.2, 0.3])


@pytest.fixture(scope="module")
def ur5() -> tq.Robot:
    return tq.Robot.from_example("ur5")


@pytest.fixture(scope="module")
def arm3() -> tq.Robot:
    return tq.Robot.planar(n_links=3, link_length=0.4)


def _task_at(robot: tq.Robot, q: np.ndarray, frame: str, orientation_cost: float, seed=0):
    """A frame task whose target is a small twist away in every direction."""
    cfg = tq.Configuration(robot, q)
    task = tq.FrameTask(frame, orientation_cost=orientation_cost, name=frame)
    pose = cfg.get_transform_frame_to_world(frame)
    twist = (
        np.random.default_rng(seed).uniform(-1.0, 1.0, 6)
        * np.r_[0.01, 0.01, 0.01, 0.02, 0.02, 0.02]
    )
    task.set_target(pose * pin.exp6(twist))
    rows = task.compute_rows(cfg, DT)
    A = rows.A * rows.cost[:, None]
    b = rows.b * rows.cost
    return cfg, task, A, b


def _planar(arm3: tq.Robot, delta: float):
    # q = (0, δ, −δ): the chain folds by δ; δ = 0 is fully stretched.
    return _task_at(arm3, np.array([0.0, delta, -delta]), "end_effector", 0.0)


def _ur5(ur5: tq.Robot, joint: int, value: float):
    q = UR5_REGULAR.copy()
    q[joint] = value
    return _task_at(ur5, q, "ee_link", 1.0)


def _cases(arm3, ur5, delta):
    return {
        "planar_stretched": _planar(arm3, delta),
        "ur5_wrist_aligned": _ur5(ur5, 4, delta),
        "ur5_elbow_stretched": _ur5(ur5, 2, delta),
    }


def _sigma_min(A: np.ndarray) -> float:
    return float(np.linalg.svd(A, compute_uv=False)[-1])


DELTAS = [1e-2, 1e-3, 1e-5, 1e-7, 0.0]


@pytest.mark.parametrize("delta", DELTAS)
def test_truncated_closed_form_is_bounded(arm3, ur5, delta):
    eps = 1e-4
    for name, (cfg, task, A, b) in _cases(arm3, ur5, delta).items():
        v = tq.solve([[task]], cfg, DT, method="nullspace", eps=eps)
        assert np.all(np.isfinite(v)), name
        assert np.linalg.norm(v) <= np.linalg.norm(b) / eps * (1 + 1e-12), name
        U, S, _ = np.linalg.svd(A)
        lost = U[:, : S.size][:, S <= eps]
        # The lost directions are not chased: the velocity produces nothing along them.
        assert np.allclose(lost.T @ (A @ v), 0.0, atol=1e-9), name


def test_without_truncation_velocity_blows_up_near_singularity(arm3, ur5):
    """The exact least-squares solution (eps below σ_min) grows like 1/σ_min; eps caps it."""
    for name, near in _cases(arm3, ur5, 1e-5).items():
        cfg, task, A, b = near
        s = _sigma_min(A[np.any(A != 0, axis=1)])
        exact = tq.solve([[task]], cfg, DT, method="nullspace", eps=0.1 * s)
        ls = np.linalg.lstsq(A, b, rcond=None)[0]  # independent: LAPACK's minimum norm
        assert np.allclose(exact, ls, rtol=1e-6, atol=1e-8), name
        capped = tq.solve([[task]], cfg, DT, method="nullspace", eps=1e-4)
        assert np.linalg.norm(exact) > 100 * np.linalg.norm(capped), name


@pytest.mark.parametrize("delta", [1e-3, 1e-5, 0.0])
def test_larger_eps_never_gives_larger_velocity(arm3, ur5, delta):
    for name, (cfg, task, _, _) in _cases(arm3, ur5, delta).items():
        norms = [
            np.linalg.norm(tq.solve([[task]], cfg, DT, method="nullspace", eps=eps))
            for eps in (1e-10, 1e-8, 1e-6, 1e-4, 1e-2, 1e-1)
        ]
        assert all(a >= b * (1 - 1e-9) for a, b in itertools.pairwise(norms)), (
            name,
            norms,
        )


@pytest.mark.parametrize("lam", [1e-3, 1e-2, 1e-1])
def test_damped_closed_form_is_bounded_by_one_over_two_lambda(arm3, ur5, lam):
    for delta in DELTAS:
        for name, (cfg, task, A, b) in _cases(arm3, ur5, delta).items():
            v = tq.solve([[task]], cfg, DT, method="nullspace", damping=lam)
            # Independent formula: Aᵀ (A Aᵀ + λ² I)⁻¹ b, by a linear solve, no SVD.
            ref = A.T @ np.linalg.solve(A @ A.T + lam**2 * np.eye(A.shape[0]), b)
            assert np.allclose(v, ref, atol=1e-9 * (1 + np.linalg.norm(ref))), (name, delta)
            assert np.linalg.norm(v) <= np.linalg.norm(b) / (2 * lam) * (1 + 1e-9), (name, delta)


def test_more_damping_never_gives_larger_velocity(arm3, ur5):
    for name, (cfg, task, _, _) in _cases(arm3, ur5, 1e-5).items():
        norms = [
            np.linalg.norm(tq.solve([[task]], cfg, DT, method="nullspace", damping=lam))
            for lam in (1e-4, 1e-3, 1e-2, 1e-1, 1.0)
        ]
        assert all(a >= b for a, b in itertools.pairwise(norms)), (name, norms)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("delta", [1e-5, 0.0])
def test_lexicographic_backends_truncate_like_the_closed_form(arm3, ur5, backend, delta):
    eps = 1e-4
    for name, (cfg, task, _, b) in _cases(arm3, ur5, delta).items():
        stack = [[task], [tq.DampingTask(cost=1e-2)]]
        ref = tq.solve(stack, cfg, DT, method="nullspace", eps=eps)
        v = tq.solve(stack, cfg, DT, solver=backend, eps=eps, fast_path=False)
        assert np.all(np.isfinite(v)), name
        assert np.linalg.norm(v) <= np.linalg.norm(b) / eps, name
        assert np.allclose(v, ref, atol=1e-5 * (1 + np.linalg.norm(ref))), (name, v - ref)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("lam", [1e-4, 1e-2])
def test_weighted_backends_are_bounded_by_one_over_two_sqrt_lambda(arm3, ur5, backend, lam):
    for delta in (1e-5, 0.0):
        for name, (cfg, task, A, b) in _cases(arm3, ur5, delta).items():
            v = tq.solve(
                [[task]], cfg, DT, method="weighted", solver=backend, damping=lam, fast_path=False
            )
            ref = np.linalg.solve(A.T @ A + lam * np.eye(A.shape[1]), A.T @ b)
            scale = 1 + np.linalg.norm(ref)
            assert np.allclose(v, ref, atol=1e-5 * scale), (name, delta)
            assert np.linalg.norm(v) <= np.linalg.norm(b) / (2 * np.sqrt(lam)) + 1e-5 * scale


@pytest.mark.parametrize("method", ["lexicographic", "weighted"])
@pytest.mark.parametrize("backend", BACKENDS)
def test_limits_hold_at_singularity(ur5, method, backend):
    """With the limits on, the singular UR5 still gets a velocity inside them."""
    cfg, task, _, _ = _ur5(ur5, 4, 0.0)
    limits = [ConfigurationLimit(gain=0.5), VelocityLimit()]
    # A 5 cm jump: with the closed form the velocity would be far beyond v_max.
    target = task.target.copy()
    target.translation = target.translation + np.array([0.05, -0.03, 0.04])
    task.set_target(target)
    v = tq.solve(
        [[task], [tq.DampingTask(cost=1e-2)]],
        cfg,
        DT,
        method=method,
        solver=backend,
        limits=limits,
        damping=1e-4 if method == "weighted" else None,
        fast_path=False,
    )
    assert np.all(np.isfinite(v))
    v_max = ur5.model.velocityLimit
    assert np.all(np.abs(v) <= v_max * (1 + 1e-6) + 1e-6)
    free = tq.solve([[task]], cfg, DT, method="nullspace")
    assert np.max(np.abs(free) / v_max) > 1.0  # the limits really were needed
