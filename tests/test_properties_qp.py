"""Property tests on random robots, stacks and states (hypothesis).

Random planar chains (2 to 12 links, random lengths, position and velocity
limits), random states (inside, on or slightly outside the limits) and random
stacks of frame, posture, linear and inequality tasks. For every draw:

- ``v`` is finite and keeps the hard velocity box of the limits;
- the lexicographic QP is optimal level by level against the independent
  full-space cascade of ``tests/_reference.py`` (quadprog, no null-space
  reduction, no fast path);
- the backends agree with each other (level residuals; ``v`` itself for the
  exact ones, whose minimum-norm tail makes it unique);
- with no limit active, both QP methods equal their closed-form references
  (``taskqp.testing.compare``).

Every draw is feasible by construction (the limits' box is never empty and the
hard row is only added when ``v = 0`` keeps every bound), so an
``InfeasibleError`` is always a failure. daqp must solve every draw; quadprog,
proxqp and osqp may refuse a degenerate or ill-conditioned one with a
``SolverError`` naming the backend (measured over 300 draws x 2 methods:
quadprog 1, proxqp 14, osqp 0 refusals, daqp 0 — quadprog on nearly dependent
active rows, proxqp at its iteration limit, mostly on weighted QPs with the
default λ = 1e-9), but must never return a wrong velocity.

The CI profile (``HYPOTHESIS_PROFILE=ci``, see conftest) runs 40 draws per
property, derandomised here so that CI is reproducible; ``HYPOTHESIS_PROFILE=dev``
runs 300 fresh draws. A failing draw prints ``params``: rebuild it with
``build_draw(*params)``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import pytest
from _backends import FIRST_ORDER, REGISTERED_EXACT
from _reference import level_equality_rows, level_inequality_rows, lexicographic_reference
from hypothesis import given, settings
from hypothesis import strategies as st

import taskqp as tq
import taskqp.testing
from taskqp.exceptions import InfeasibleError, SolverError
from taskqp.limits import ConfigurationLimit, VelocityLimit, velocity_box

# These tests start outside the joint limits on purpose: the warning is expected there.
pytestmark = pytest.mark.filterwarnings("ignore::taskqp.limits.configuration.OutsideLimitsWarning")

DT = 0.01
EPS = 1e-9  # below every σ a draw keeps (filtered), so truncation is not in play
#: Same draws on every CI run (the dev profile explores fresh ones).
_settings = settings(derandomize=os.environ.get("HYPOTHESIS_PROFILE", "ci") == "ci")
#: Backends that must solve every draw; the others may refuse with a SolverError.
MUST_SOLVE = tuple(REGISTERED_EXACT)


@dataclass
class Draw:
    #: build_draw's arguments, so a failing draw can be rebuilt by hand
    params: tuple
    robot: tq.Robot
    cfg: tq.Configuration
    stack: tq.Stack
    limits: list
    constraints: list
    inside: bool


def _chain(rng: np.random.Generator, n: int) -> tq.Robot:
    return tq.Robot.planar(
        n_links=n,
        link_length=rng.uniform(0.1, 0.6, n),
        q_min=rng.uniform(-2.5, -0.2, n),
        q_max=rng.uniform(0.2, 2.5, n),
        v_max=rng.uniform(0.3, 3.0, n),
    )


def _state(rng: np.random.Generator, robot: tq.Robot, where: str) -> np.ndarray:
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    q = rng.uniform(lo, hi)
    if where == "on":
        k = rng.integers(robot.nq)
        q[k] = lo[k] if rng.random() < 0.5 else hi[k]
    elif where == "outside":
        k = rng.integers(robot.nq)
        q[k] = hi[k] + rng.uniform(0.001, 0.1) if rng.random() < 0.5 else lo[k] - 0.05
    return q


def _frame_task(rng, robot, cfg, k: int) -> tq.FrameTask:
    frames = ["end_effector"] + [f"link{i}" for i in range(1, robot.nq)]
    frame = frames[rng.integers(len(frames))]
    task = tq.FrameTask(
        frame,
        position_cost=rng.uniform(0.5, 2.0),
        orientation_cost=float(rng.choice([0.0, 0.3])),
        gain=rng.uniform(0.1, 1.0),
        name=f"frame{k}:{frame}",
    )
    # In-plane target motion only (x, y, yaw): the other rows of a planar chain are zero.
    twist = np.zeros(6)
    twist[[0, 1, 5]] = rng.uniform(-0.05, 0.05, 3)
    task.set_target(cfg.get_transform_frame_to_world(frame) * pin.exp6(twist))
    return task


def _task(rng, robot, cfg, k: int):
    n = robot.nv
    kind = rng.integers(3)
    if kind == 0:
        return _frame_task(rng, robot, cfg, k)
    if kind == 1:
        target = cfg.q + rng.uniform(-0.3, 0.3, n)
        return tq.PostureTask(target=target, cost=rng.uniform(0.1, 1.0), name=f"posture{k}")
    m = int(rng.integers(1, min(3, n) + 1))
    return tq.LinearTask(rng.standard_normal((m, n)), rng.standard_normal(m), name=f"linear{k}")


def build_draw(n: int, n_levels: int, where: str, seed: int, with_inequalities: bool) -> Draw:
    """One random problem (a plain function, so a failing draw can be rebuilt by hand)."""
    rng = np.random.default_rng(seed)
    robot = _chain(rng, n)
    cfg = tq.Configuration(robot, _state(rng, robot, where))
    levels = []
    for k in range(n_levels):
        if with_inequalities and k > 0 and rng.random() < 0.25:
            m = int(rng.integers(1, 3))
            A = rng.standard_normal((m, n))
            levels.append(
                [tq.LinearInequalityTask(A, -rng.uniform(0, 0.2, m), rng.uniform(0, 0.2, m))]
            )
        else:
            levels.append([_task(rng, robot, cfg, k) for _ in range(int(rng.integers(1, 3)))])
    limits = [ConfigurationLimit(gain=float(rng.uniform(0.2, 1.0))), VelocityLimit()]
    constraints = []
    if where == "inside" and rng.random() < 0.5:
        # v = 0 keeps every bound when q is inside its range, so this always holds.
        row = rng.standard_normal((1, n))
        constraints = [tq.LinearTask(row, [0.0], name="hard_row")]
    params = (n, n_levels, where, seed, with_inequalities)
    return Draw(params, robot, cfg, tq.Stack(levels), limits, constraints, where == "inside")


@st.composite
def draws(draw, with_inequalities: bool = True) -> Draw:
    n = draw(st.integers(2, 12))
    n_levels = draw(st.integers(1, 4))
    where = draw(st.sampled_from(["inside", "on", "outside"]))
    seed = draw(st.integers(0, 2**31 - 1))
    return build_draw(n, n_levels, where, seed, with_inequalities)


def _solve(d: Draw, method: str, solver: str, **kw) -> np.ndarray:
    return tq.solve(
        d.stack,
        d.cfg,
        DT,
        method=method,
        solver=solver,
        limits=d.limits,
        constraints=d.constraints,
        eps=EPS,
        fast_path=False,
        **kw,
    )


def _try(d: Draw, method: str, solver: str, **kw) -> np.ndarray | None:
    """``v``, or None when a backend allowed to refuse raises a (non-infeasible) SolverError."""
    try:
        return _solve(d, method, solver, **kw)
    except SolverError as exc:
        if solver in MUST_SOLVE or isinstance(exc, InfeasibleError):
            raise
        assert solver in exc.args[0], "the error must name the backend"
        return None


def _levels(d: Draw) -> list:
    out = []
    if d.constraints:
        rows = d.constraints[0].compute_rows(d.cfg, DT)
        out.append(("eq", rows.A, rows.b))
    for level in d.stack:
        ineq = level_inequality_rows(level, d.cfg, DT)
        if ineq:
            out.append(("ineq", ineq[0].A, ineq[0].lower, ineq[0].upper))
        else:
            A, b, _ = level_equality_rows(level, d.cfg, DT)
            out.append(("eq", A, b))
    return out


def _values(levels: list, v: np.ndarray) -> list[float]:
    """Each level's optimised quantity at v: residual norm, or slack norm for inequalities."""
    vals = []
    for item in levels:
        if item[0] == "eq":
            vals.append(float(np.linalg.norm(item[1] @ v - item[2])))
        else:
            Av = item[1] @ v
            vals.append(
                float(np.linalg.norm(np.maximum(item[2] - Av, 0) + np.maximum(Av - item[3], 0)))
            )
    return vals


def _well_conditioned(levels: list, nv: int) -> bool:
    """Every level's rows, restricted to the freedom left above, keep σ > 1e-4 or exactly 0.

    The reference has no truncation, taskqp truncates at EPS: the two agree
    when no singular value lies in between. Degenerate draws are skipped.
    """
    Z = np.eye(nv)
    for item in levels:
        if Z.shape[1] == 0:
            return True
        M = item[1] @ Z
        s = np.linalg.svd(M, compute_uv=False)
        if np.any((s > 1e-12) & (s < 1e-4)):
            return False
        if item[0] == "eq":
            _, S, Vt = np.linalg.svd(M)
            p = int(np.count_nonzero(S > 1e-12))
            Z = Z @ Vt[p:].T
    return True


@_settings
@given(draws())
def test_velocity_finite_and_box_holds(d: Draw):
    box = velocity_box(d.limits, d.cfg, DT)
    for method in ("lexicographic", "weighted"):
        for solver in ("daqp", "osqp"):
            v = _try(d, method, solver)
            if v is None:
                continue
            assert np.all(np.isfinite(v))
            tol = 1e-8 if solver == "daqp" else 1e-5
            scale = 1.0 + np.max(np.abs(v))
            assert np.all(v >= box.lower - tol * scale), (method, solver)
            assert np.all(v <= box.upper + tol * scale), (method, solver)
            for c in d.constraints:
                rows = c.compute_rows(d.cfg, DT)
                assert np.allclose(rows.A @ v, rows.b, atol=1e-6 * scale), (method, solver)


@_settings
@given(draws())
def test_lexicographic_optimal_against_reference(d: Draw):
    levels = _levels(d)
    if not _well_conditioned(levels, d.robot.nv):
        return
    box = velocity_box(d.limits, d.cfg, DT)
    try:
        _, best = lexicographic_reference(levels, d.robot.nv, box.lower, box.upper)
    except RuntimeError:  # the reference's own quadprog cascade gave up: nothing to compare
        return
    v = _solve(d, "lexicographic", "daqp")
    got = _values(levels, v)
    for k, (a, b) in enumerate(zip(got, best, strict=True)):
        # Level by level: no better than the reference is possible, and no worse is accepted.
        assert abs(a - b) <= 1e-6 * (1.0 + b), f"level {k}: taskqp {a:.9g}, reference {b:.9g}"


@_settings
@given(draws())
def test_backends_agree(d: Draw):
    levels = _levels(d)
    if not _well_conditioned(levels, d.robot.nv):
        return
    for method in ("lexicographic", "weighted"):
        # Weighted: λ = 1e-4 makes v unique to useful accuracy; with the default 1e-9 a
        # rank-deficient stack leaves v determined only to (solver tolerance)/λ.
        kw = {"damping": 1e-4} if method == "weighted" else {}
        ref = _solve(d, method, "daqp", **kw)
        ref_vals = _values(levels, ref)
        v_qp = _try(d, method, "quadprog", **kw)
        if v_qp is not None:
            assert np.allclose(v_qp, ref, atol=1e-6 * (1 + np.max(np.abs(ref)))), method
        for solver in FIRST_ORDER:
            v = _try(d, method, solver, **kw)
            if v is not None:
                vals = _values(levels, v)
                assert np.allclose(vals, ref_vals, atol=1e-4 * (1 + max(ref_vals))), (
                    method,
                    solver,
                )


@_settings
@given(draws(with_inequalities=False))
def test_qp_equals_closed_form_when_nothing_is_active(d: Draw):
    # Wide limits from a state inside the range: nothing can be active unless the
    # stack asks for a huge velocity, in which case the run reports it as active.
    robot = d.robot
    q = np.clip(d.cfg.q, robot.model.lowerPositionLimit + 0.1, robot.model.upperPositionLimit - 0.1)
    cfg = tq.Configuration(robot, q)
    stack = tq.Stack(
        [[_task(np.random.default_rng(k), robot, cfg, k)] for k in range(len(d.stack))]
    )
    wide = [ConfigurationLimit(gain=1.0), VelocityLimit(v_max=np.full(robot.nv, 1e3))]
    solvers = ("daqp", "proxqp")
    # The weighted QP gets λ = 1e-4: with the default 1e-9 a rank-deficient stack
    # leaves directions whose cost changes by 1e-11 over 0.1 rad/s, where v is not
    # determined to any useful accuracy (the residuals still agree).
    report = tq.testing.compare(
        stack, cfg, DT, limits=wide, methods=("lexicographic",), solvers=solvers
    )
    weighted = tq.testing.compare(
        stack, cfg, DT, limits=wide, methods=("weighted",), solvers=solvers, damping=1e-4
    )
    report.runs += weighted.runs
    compared = [r for r in report.runs if not r.active]
    for run in compared:
        assert run.agrees, str(report)
