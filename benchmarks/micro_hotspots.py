"""Micro-timings of taskqp's per-step pieces next to a lean equivalent, on Talos.

    python benchmarks/micro_hotspots.py

Each line times one piece of the hot path as taskqp does it today and a lean
version computing the same numbers (checked equal before timing), so that
``PROFILE.md`` can say what a change would save. Best of 5 repeats, µs.
"""

from __future__ import annotations

import sys
import timeit
from functools import lru_cache
from pathlib import Path

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parent))

import problems as pb

import taskqp as tq


def us(fn, number: int = 2000) -> float:
    return min(timeit.repeat(fn, number=number, repeat=5)) / number * 1e6


def lean_frame_rows(
    model, data, fid: int, target: pin.SE3, gain: float, dt: float, cost: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """One error transform, one Jacobian, costs folded in once."""
    err = target.actInv(data.oMf[fid])
    J = pin.Jlog6(err) @ pin.getFrameJacobian(model, data, fid, pin.LOCAL)
    return J * cost[:, None], (-(gain / dt) * cost) * pin.log6(err).vector


@lru_cache(maxsize=64)
def _strict_lower(p: int, m: int) -> tuple[np.ndarray, np.ndarray]:
    return np.tril_indices(p, -1, m)


def hierarchy_qr(levels: list[tuple[np.ndarray, np.ndarray]], nv: int, eps: float):
    """Strict hierarchy with nothing active, by one pivoted QR per level (no SVD).

    The same recursion as the closed form: each level's least-squares step in
    the freedom left above, and the freedom basis updated by the QR's
    reflectors. LAPACK is called directly (``dgeqp3``, ``dormqr``, ``dtrtrs``,
    ``dpotrf``): for these sizes numpy's and scipy's wrappers cost more than
    the factorisation. The rank is read from the pivoted R's diagonal
    (``|r_ii| > eps``), which matches the closed form's singular-value
    truncation unless a singular value sits within a small factor of ``eps``.
    """
    from scipy.linalg import lapack

    v = np.zeros(nv)
    Z = np.eye(nv)
    for A, b in levels:
        r = Z.shape[1]
        if r == 0:
            break
        M = A @ Z  # m x r
        m = M.shape[0]
        qr, jpvt, tau, _, _ = lapack.dgeqp3(M.T)  # Mᵀ[:, piv] = Q R
        k = min(m, r)
        p = int(np.count_nonzero(np.abs(qr.diagonal()[:k]) > eps))
        c = (b - A @ v)[jpvt - 1]  # M[piv] Q_p = R_pᵀ, so the rows read R_pᵀ y ≈ c
        if p == m:  # full row rank: one triangular solve (dtrtrs reads the upper triangle)
            y, _ = lapack.dtrtrs(qr[:p, :p], c, lower=0, trans=1)
        else:  # fewer directions than rows: the p x p normal equations
            Rp = qr[:p, :].copy()
            Rp[_strict_lower(p, m)] = 0.0  # clear the reflectors stored below R
            L, _ = lapack.dpotrf(Rp @ Rp.T, lower=1, clean=1)
            y, _ = lapack.dpotrs(L, Rp @ c, lower=1)
        ZQ, _, _ = lapack.dormqr("R", "N", qr[:, :k], tau[:k], Z, max(1, 64 * nv))
        v = v + ZQ[:, :p] @ y
        Z = ZQ[:, p:]
    return v


def backend_overhead() -> list[tuple[str, float, float]]:
    """A level QP captured on Talos (jump, past the first jump) through taskqp's daqp backend."""
    import daqp
    import harness

    from taskqp.backends import get_backend
    from taskqp.backends._daqp_arrays import to_daqp
    from taskqp.backends.checks import verify
    from taskqp.backends.qp import prepare

    problem = pb.talos("jump")
    runner = harness.TaskqpRunner(problem, "lexicographic", "daqp")
    runner.reset()
    backend = runner.engine.backend
    caught = []
    solve = backend.solve

    def spy(qp, slot=0, level=None):
        caught.append((qp, slot, level))
        return solve(qp, slot=slot, level=level)

    backend.solve = spy
    for k in range(230):
        runner.set_time(k * problem.dt)
        runner.integrate(runner.solve())
    qp, slot, level = max(caught[-8:], key=lambda c: c[0].n)
    fresh = get_backend("daqp")
    fresh.solve(qp, slot=slot, level=level)
    dense = prepare(qp, "daqp", level)
    arrays = to_daqp(dense)
    H = np.ascontiguousarray(dense.H)
    model = daqp.Model()
    model.setup(H, dense.g, arrays.A, arrays.bupper, arrays.blower, arrays.sense)

    def warm():
        model.update(H=H, f=dense.g, A=arrays.A, bupper=arrays.bupper, blower=arrays.blower)
        return model.solve()

    x = np.array(warm()[0])
    m = 0 if qp.C is None else qp.C.shape[0]
    return [
        (
            f"daqp backend.solve, one level QP (n={qp.n}, {m} rows) vs DAQP update+solve",
            us(lambda: fresh.solve(qp, slot=slot, level=level)),
            us(warm),
        ),
        (
            "  of which prepare() / to_daqp() / verify()",
            us(lambda: prepare(qp, "daqp", level))
            + us(lambda: to_daqp(dense))
            + us(lambda: verify(dense, x, 1e-8, "daqp", level)),
            float("nan"),
        ),
    ]


def main() -> None:
    problem = pb.talos("circle")
    built = pb.build_taskqp(problem)
    cfg = built.configuration
    # Non-zero errors everywhere, so that the equality checks below mean something.
    built.set_time(0.3)
    built.tasks["com"].set_target(built.initial_targets["com"] + np.array([0.01, 0.02, -0.01]))
    cfg.update(cfg.q + 0.01 * np.sin(np.arange(cfg.nq)) * (np.arange(cfg.nq) >= 7))
    dt = problem.dt
    model, data = cfg.model, cfg.data
    q = cfg.q
    out: list[tuple[str, float, float]] = []

    # 1. Configuration.update: validation loop vs the two Pinocchio calls.
    def lean_update() -> None:
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)

    out.append(
        ("Configuration.update (check_q + kinematics)", us(lambda: cfg.update(q)), us(lean_update))
    )

    # 2. Frame task rows.
    task = built.tasks["left_gripper"]
    fid = model.getFrameId(task.frame)
    rows = task.compute_rows(cfg, dt)
    A_lean, b_lean = lean_frame_rows(model, data, fid, task.target, task.gain, dt, rows.cost)
    assert np.allclose(rows.A * rows.cost[:, None], A_lean) and np.allclose(
        rows.b * rows.cost, b_lean
    )
    out.append(
        (
            "FrameTask.compute_rows + weighting (one frame)",
            us(lambda: task.compute_rows(cfg, dt).weighted),
            us(lambda: lean_frame_rows(model, data, fid, task.target, task.gain, dt, rows.cost)),
        )
    )

    # 3. Posture task rows (revolute joints: the Jacobian is a constant selection).
    posture = built.tasks["posture"]
    prow = posture.compute_rows(cfg, dt)
    sel = np.eye(cfg.nv)[6:]
    target = posture.target

    def lean_posture():
        return sel, -(posture.gain / dt) * pin.difference(model, target, q)[6:]

    assert np.allclose(prow.A, lean_posture()[0]) and np.allclose(prow.b, lean_posture()[1])
    out.append(
        ("PostureTask.compute_rows", us(lambda: posture.compute_rows(cfg, dt)), us(lean_posture))
    )

    # 4. CoM task rows (first use after an update computes the CoM Jacobian).
    com = built.tasks["com"]

    def com_rows():
        cfg._com_valid = False
        return com.compute_rows(cfg, dt)

    def lean_com():
        Jc = pin.jacobianCenterOfMass(model, data, q, False)
        return Jc, -(com.gain / dt) * (data.com[0] - com.target)

    out.append(("ComTask.compute_rows (incl. CoM Jacobian)", us(com_rows), us(lean_com)))

    # 5. Whole stack rows, as the Python formulations lay them out (each task's own rows).
    from taskqp.problem.layout import ProblemLayout

    stack = pb.taskqp_stack(problem, built)
    layout = ProblemLayout(stack, [], [], cfg, dt, kernel_rows=False)
    out.append(
        (
            "ProblemLayout.fill (Python rows), all 4 Talos levels",
            us(lambda: layout.fill(cfg, dt), 500),
            float("nan"),
        )
    )

    # 6. The cascade's factorisations: SVD (full) per level vs pivoted QR per level.
    layout.fill(cfg, dt)
    levels = [tuple(x.copy() for x in layout.level(k).weighted) for k in range(layout.levels)]
    eps = 1e-4
    ref = tq.Solver(stack, method="nullspace").solve(cfg, dt)
    assert np.max(np.abs(ref)) > 1e-2  # a real velocity, not the trivial zero
    v_qr = hierarchy_qr(levels, cfg.nv, eps)
    assert np.allclose(ref, v_qr, atol=1e-8), np.max(np.abs(ref - v_qr))

    def svd_cascade():
        v = np.zeros(cfg.nv)
        Z = np.eye(cfg.nv)
        for A, b in levels:
            M = A @ Z
            U, S, Vt = np.linalg.svd(M, full_matrices=True)
            p = int(np.count_nonzero(S > eps))
            V = Vt.T
            v = v + Z @ (V[:, :p] @ ((U[:, :p].T @ (b - A @ v)) / S[:p]))
            Z = Z @ V[:, p:]
        return v

    assert np.allclose(svd_cascade(), ref, atol=1e-8)
    out.append(
        (
            "hierarchy linear algebra: full SVD per level vs pivoted QR per level",
            us(svd_cascade, 500),
            us(lambda: hierarchy_qr(levels, cfg.nv, eps), 500),
        )
    )

    # 7. Weighted normal equations: Cholesky solve of the stacked rows.
    A = np.vstack([x[0] for x in levels])
    b = np.concatenate([x[1] for x in levels])
    lam = 1e-12

    def chol():
        H = A.T @ A + lam * np.eye(cfg.nv)
        L = np.linalg.cholesky(H)
        return np.linalg.solve(L.T, np.linalg.solve(L, A.T @ b))

    from scipy.linalg import lapack

    def cho_solve():
        H = A.T @ A
        H.flat[:: cfg.nv + 1] += lam
        L, _ = lapack.dpotrf(H, lower=1, clean=0)
        return lapack.dpotrs(L, A.T @ b, lower=1)[0]

    assert np.allclose(chol(), cho_solve())
    out.append(
        (
            "weighted normal equations: np.linalg.cholesky + 2 solves vs LAPACK dpotrf/dpotrs",
            us(chol),
            us(cho_solve),
        )
    )

    # 8. Limits: velocity_box (names per index) vs the same bounds as two array operations.
    from taskqp.limits import velocity_box

    limits = built.limits
    box = velocity_box(limits, cfg, dt)
    iv = np.flatnonzero(np.isfinite(box.upper) & np.isfinite(box.lower))
    q_lo = model.lowerPositionLimit[
        iv + 1
    ]  # one-DoF joints after the free-flyer: idx_q = idx_v + 1
    q_hi = model.upperPositionLimit[iv + 1]
    v_max = model.velocityLimit[iv]
    gain = limits[0].gain

    def lean_box():
        qi = cfg.q[iv + 1]
        lo = np.full(cfg.nv, -np.inf)
        hi = np.full(cfg.nv, np.inf)
        lo[iv] = np.maximum(gain * (q_lo - qi) / dt, -v_max)
        hi[iv] = np.minimum(gain * (q_hi - qi) / dt, v_max)
        return lo, hi

    lo, hi = lean_box()
    assert np.allclose(lo[iv], box.lower[iv]) and np.allclose(hi[iv], box.upper[iv])
    out.append(
        (
            "velocity_box(ConfigurationLimit, VelocityLimit)",
            us(lambda: velocity_box(limits, cfg, dt)),
            us(lean_box),
        )
    )

    # 9. One lexicographic level QP through the daqp backend vs DAQP's own warm solve.
    out += backend_overhead()

    print(f"{'piece':<76} {'taskqp µs':>10} {'lean µs':>9}")
    for name, a, b_ in out:
        print(f"{name:<76} {a:10.1f} {b_:9.1f}")


if __name__ == "__main__":
    main()
