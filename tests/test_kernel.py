"""The compiled kernel (``taskqp._kernel``) held to independent computations.

``solver=None`` (the default) and ``solver="kernel"`` run the C++ cascade and
weighted QP; ``solver="daqp"`` runs the readable Python formulations. What is
checked, and against what (see ``tests/_kernel_cases.py`` for the checks):

1. the kernel's dense QP (``solve_qp``) against quadprog and daqp through
   qpsolvers, and against its own KKT conditions; infeasible QPs say so;
2. the cascade against the Python reference at the same configurations (the
   kernel's velocity integrated): equal velocities where neither used a QP;
   where bounds bind, the box and hard rows hold and the kernel's answer is
   optimal level by level against a full-space quadprog reference (two
   level-optimal answers of a degenerate problem may differ, so the velocities
   are not compared there); equal ranks and freedoms per level;
3. the weighted QP against the Python ``WeightedQP`` and the closed-form
   weighted least squares;
4. custom Python tasks run on the kernel path;
5. the Python backends stay selectable and agree with the kernel;
6. a step the kernel cannot finish is solved by the reference (``fallback``),
   and conflicting hard constraints raise ``InfeasibleError`` naming them;
7. without a built kernel the default path warns and still solves, and
   ``solver="kernel"`` says how to build it;
8. the problem layout holds the rows the independent gathering gives, and
   compiles itself again when a cost switches rows off.
"""

from __future__ import annotations

import os
import warnings

import numpy as np
import pytest
from _kernel_cases import (
    DT,
    UNRELIABLE_REFERENCES,
    assert_hard_rows_hold,
    assert_level_optimal,
    gather,
    joint_problem,
    kkt_violation,
    level_optimality,
    moved,
    panda_problem,
    planar_problem,
    random_qp,
    reference_qp,
    solve_kernel_qp,
    talos_inside,
    talos_stack,
    talos_tasks,
    violation,
    well_separated,
)
from _reference import level_equality_rows
from hypothesis import given, settings
from hypothesis import strategies as st

import taskqp as tq
import taskqp.kernel
from taskqp.exceptions import InfeasibleError, SolverError, UnsupportedError
from taskqp.tasks.task import InequalityRows, InequalityTask, TaskRows

#: Same draws on every CI run, as the other property suites (the dev profile explores).
_ci = settings(derandomize=os.environ.get("HYPOTHESIS_PROFILE", "ci") == "ci")

pytestmark = pytest.mark.skipif(
    not taskqp.kernel.available(), reason="taskqp was installed without its compiled kernel"
)

#: Level optimality, relative to the level's scale (see assert_level_optimal, which
#: also allows for what the regulariser μ costs where bounds bind). An inequality
#: level whose slacks μ leaves at ~1e-11 where 0 is reachable makes the lower levels
#: hold those slacks, which at a degenerate vertex costs them up to ~1e-6 of residual
#: (the Python cascade does exactly the same: measured, not a kernel fault).
LEVEL_RTOL = 1e-6
#: The default truncation of the cascade (tq.Solver's eps).
EPS = 1e-4


# =============================================================== 1. the QP
@_ci
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(1, 10),
    me=st.integers(0, 4),
    mc=st.integers(0, 12),
    diagonal=st.booleans(),
    p_inf=st.sampled_from([0.0, 0.3, 0.7]),
    box=st.booleans(),
)
def test_qp_matches_quadprog_and_daqp(seed, n, me, mc, diagonal, p_inf, box):
    qp = random_qp(seed, n, min(me, n), mc, diagonal, p_inf, box)
    status, name, x, y, z, z_box, _ = solve_kernel_qp(qp, diagonal)
    assert status == 0, name
    scale = 1.0 + np.max(np.abs(x))
    for solver in ("quadprog", "daqp"):
        ref = reference_qp(qp, solver)
        assert ref is not None, f"{solver} refused a feasible QP"
        np.testing.assert_allclose(x, ref, rtol=0, atol=1e-8 * (1.0 + np.max(np.abs(ref))))
    kkt = kkt_violation(qp, x, y, z, z_box)
    g_scale = 1.0 + np.max(np.abs(qp["g"])) + np.max(np.abs(qp["H"])) * scale
    assert kkt["stationarity"] <= 1e-9 * g_scale, kkt
    assert kkt["feasibility"] <= 1e-9 * scale, kkt
    assert kkt["complementarity"] <= 1e-8 * g_scale * scale, kkt


@_ci
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(2, 8),
    mc=st.integers(0, 6),
)
def test_qp_redundant_equalities_are_dropped_not_fatal(seed, n, mc):
    """A repeated (consistent) equality changes nothing: same x as without it."""
    qp = random_qp(seed, n, 2, mc, False, 0.3, True)
    rng = np.random.default_rng(seed + 1)
    A = np.vstack([qp["A_eq"], rng.uniform(-2, 2) * qp["A_eq"][:1]])
    doubled = dict(qp, A_eq=A, b_eq=A @ np.linalg.lstsq(qp["A_eq"], qp["b_eq"], rcond=None)[0])
    status, name, x, *_ = solve_kernel_qp(doubled)
    assert status == 0, name
    ref = reference_qp(qp, "quadprog")
    np.testing.assert_allclose(x, ref, rtol=0, atol=1e-8 * (1.0 + np.max(np.abs(ref))))


def _infeasible_qp(seed: int, n: int, kind: str) -> dict:
    rng = np.random.default_rng(seed)
    qp = random_qp(seed, n, 1, 3, False, 0.2, True)
    a = rng.standard_normal(n)
    gap = rng.uniform(0.01, 2.0)
    if kind == "rows":  # a x >= t + gap and a x <= t
        t = float(rng.standard_normal())
        qp["C"] = np.vstack([qp["C"], a, a])
        qp["l"] = np.concatenate([qp["l"], [t + gap, -np.inf]])
        qp["u"] = np.concatenate([qp["u"], [np.inf, t]])
    elif kind == "equalities":  # the same row twice with different right-hand sides
        qp["A_eq"] = np.vstack([qp["A_eq"], a, 2.0 * a])
        qp["b_eq"] = np.concatenate([qp["b_eq"], [1.0, 2.0 + gap]])
    elif kind == "box":  # a row out of the box's reach
        lb, ub = -np.ones(n), np.ones(n)
        reach = float(np.abs(a).sum())
        qp["lb"], qp["ub"] = lb, ub
        qp["C"] = np.vstack([qp["C"], a])
        qp["l"] = np.concatenate([qp["l"], [reach + gap]])
        qp["u"] = np.concatenate([qp["u"], [np.inf]])
        qp["A_eq"], qp["b_eq"] = qp["A_eq"][:0], qp["b_eq"][:0]
    else:  # an equality outside the box
        qp["lb"], qp["ub"] = -np.ones(n), np.ones(n)
        e = np.zeros(n)
        e[int(rng.integers(n))] = 1.0
        qp["A_eq"], qp["b_eq"] = e[None, :], np.array([1.0 + gap])
        qp["C"], qp["l"], qp["u"] = qp["C"][:0], qp["l"][:0], qp["u"][:0]
    return qp


@_ci
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(1, 8),
    kind=st.sampled_from(["rows", "equalities", "box", "equality_vs_box"]),
)
def test_qp_reports_infeasible(seed, n, kind):
    qp = _infeasible_qp(seed, n, kind)
    status, name, *_ = solve_kernel_qp(qp)
    assert (status, name) == (1, "infeasible")
    assert reference_qp(qp, "quadprog") is None  # it really has no solution


def test_qp_solves_the_captured_degenerate_qps():
    """The QPs of tests/_qp_fixtures.py on which DAQP / ProxQP called a feasible QP infeasible."""
    import _qp_fixtures as fx

    cases = [
        (np.diag(fx.DEGENERATE_H_DIAG), fx.DEGENERATE_G, fx.DEGENERATE_C, fx.DEGENERATE_L,
         fx.DEGENERATE_U),
        (fx.PROXQP_SPURIOUS_H, fx.PROXQP_SPURIOUS_G, fx.PROXQP_SPURIOUS_C, fx.PROXQP_SPURIOUS_L,
         fx.PROXQP_SPURIOUS_U),
        (fx.DAQP_VERTEX_H, fx.DAQP_VERTEX_G, fx.DAQP_VERTEX_C, fx.DAQP_VERTEX_L, fx.DAQP_VERTEX_U),
    ]  # fmt: skip
    for H, g, C, l, u in cases:
        H, g = np.asarray(H, float), np.asarray(g, float)
        n = g.size
        qp = {
            "H": H, "g": g, "A_eq": np.zeros((0, n)), "b_eq": np.zeros(0),
            "C": np.asarray(C, float), "l": np.asarray(l, float), "u": np.asarray(u, float),
            "lb": np.zeros(0), "ub": np.zeros(0),
        }  # fmt: skip
        for diagonal in (False, True):
            status, name, x, y, z, z_box, _ = solve_kernel_qp(qp, diagonal)
            assert status == 0, name
            kkt = kkt_violation(qp, x, y, z, z_box)
            assert max(kkt.values()) <= 1e-10, kkt


def test_qp_status_codes():
    from taskqp import _kernel

    H, g = np.eye(3), np.array([1.0, 2.0, 3.0])
    none, empty = np.zeros((0, 3)), np.zeros(0)
    assert _kernel.solve_qp(-H, g, none, empty, none, empty, empty, empty, empty)[0] == 3
    lb, ub = np.ones(3), -np.ones(3)  # crossed box
    assert _kernel.solve_qp(H, g, none, empty, none, empty, empty, lb, ub)[0] == 4
    C = np.random.default_rng(0).standard_normal((30, 3))
    out = _kernel.solve_qp(
        H, g, none, empty, C, np.full(30, -np.inf), np.full(30, -0.01), empty, empty,
        max_iterations=1,
    )  # fmt: skip
    assert out[:2] == (2, "maximum iterations reached")


# ======================================================= 2. the cascade
class Tally:
    """How many states were compared where neither used a QP, and where bounds bound."""

    def __init__(self) -> None:
        self.closed_form = 0
        self.binding = 0
        self.reference_refused = 0
        self.fallbacks = 0


class Reference:
    """The Python cascade on daqp; at a state where daqp refuses (a SolverError), on quadprog.

    The Python path's backends can fail where the kernel does not (DAQP's answer
    breaking a row beyond its tolerance, quadprog finding no solution at a
    degenerate vertex); that is no verdict on the kernel. If both refuse, there is
    no reference velocity at that state and only the independent checks remain.
    """

    def __init__(self, stack, **kw) -> None:
        self.solvers = {name: tq.Solver(stack, solver=name, **kw) for name in ("daqp", "quadprog")}
        self.last_result = None

    def solve(self, cfg, dt, tally=None):
        for solver in self.solvers.values():
            try:
                v = solver.solve(cfg, dt)
            except SolverError:
                if tally is not None:
                    tally.reference_refused += 1
                continue
            self.last_result = solver.last_result
            return v
        self.last_result = None
        return None


def compare_step(stack, cfg, limits, constraints, kernel_solver, reference, dt, tally,
                 what="", eps=EPS):  # fmt: skip
    """Solve both at ``cfg``; check what the module docstring says; return the kernel's v."""
    g = gather(stack, constraints, limits, cfg, dt)  # before solving (limits may keep state)
    v = kernel_solver.solve(cfg, dt)
    v_ref = reference.solve(cfg, dt, tally)
    res, ref = kernel_solver.last_result, reference.last_result
    if res.fallback is not None:
        # The kernel gave up and the Python cascade answered (see
        # test_kernel_finishes_level_qps_at_degenerate_vertices); the answer is still checked.
        assert res.fallback.startswith("daqp (") and res.backend == "daqp", (what, res.fallback)
        tally.fallbacks += 1
    else:
        assert res.backend == "kernel", what
    assert_hard_rows_hold(g, v, what)
    separated = well_separated(g, eps)
    if ref is not None:
        assert ref.backend in ("daqp", "qpsolvers:quadprog")
        if separated:
            got = [(lv.label, lv.rank, lv.freedom) for lv in res.levels]
            assert got == [(lv.label, lv.rank, lv.freedom) for lv in ref.levels], what
        if res.qp_calls == 0 and ref.qp_calls == 0:
            atol = 1e-9 * (1.0 + np.max(np.abs(v_ref)))
            np.testing.assert_allclose(v, v_ref, rtol=0, atol=atol, err_msg=what)
            tally.closed_form += 1
            return v
    if separated:
        assert_level_optimal(g, v, LEVEL_RTOL, what)
        tally.binding += 1
    return v


def run_pair(stack, cfg, limits, constraints, steps, dt=DT, before=None, what="", **options):
    """Kernel and reference on the same states, the kernel's velocity integrated.

    Both without the position-level projection: what is compared is the
    velocity-level law (test_contact_projection.py tests the projection).
    """
    options = {"project_constraints": False, **options}
    kernel_solver = tq.Solver(stack, limits=limits, constraints=constraints, **options)
    reference = Reference(stack, limits=limits, constraints=constraints, **options)
    tally = Tally()
    if isinstance(cfg, np.ndarray):
        cfg = tq.JointSpaceConfiguration(cfg)
    for step in range(steps):
        if before is not None:
            before(step)
        v = compare_step(
            stack, cfg, limits, constraints, kernel_solver, reference, dt, tally,
            f"{what} step {step}", options.get("eps", EPS),
        )  # fmt: skip
        cfg.integrate_inplace(v, dt)
    return tally


LEVEL_KINDS = st.lists(
    st.sampled_from(["eq", "eq", "eq2", "ineq", "mixed", "posture"]), min_size=1, max_size=4
)


@_ci
@given(
    seed=st.integers(0, 2**32 - 1),
    nv=st.integers(2, 10),
    kinds=LEVEL_KINDS,
    hard=st.sampled_from(["none", "eq", "ineq", "both", "ineq_away"]),
    v_max=st.sampled_from([0.05, 0.3, 100.0]),
)
def test_cascade_matches_reference_on_joint_stacks(seed, nv, kinds, hard, v_max):
    p = joint_problem(seed, nv, tuple(kinds), hard, v_max)
    run_pair(p.stack, p.q, p.limits, p.constraints, 3, what=f"joint_problem{p.params}")


def _solve_or_error(solver, cfg, dt):
    try:
        return solver.solve(cfg, dt), None
    except SolverError as exc:
        return None, exc


@_ci
@given(
    seed=st.integers(0, 2**32 - 1),
    nv=st.integers(2, 8),
    kinds=LEVEL_KINDS,
    hard=st.sampled_from(["none", "eq", "both"]),
    options=st.sampled_from(
        [
            {"damping": 0.05},
            {"fast_path": False},
            {"feasibility_tolerance": 1e-3},
            {"damping": 0.3, "fast_path": False},
        ]
    ),
)
def test_cascade_options_match_reference(seed, nv, kinds, hard, options):
    """Damping (σ/(σ² + λ²)), no fast path, a feasibility tolerance: as the reference.

    Where neither used a QP the velocities are equal. Where one did: without
    damping the kernel is level-optimal; with damping (not level-optimal for the
    undamped rows) the box, the hard rows and the ranks are checked. A closed-form
    step accepted within ``feasibility_tolerance`` that then breaks a bound makes
    the Python cascade raise a SolverError; the kernel must then raise too.
    """
    p = joint_problem(seed, nv, tuple(kinds), hard, 0.3)
    kw = {"limits": p.limits, "constraints": p.constraints, **options}
    kernel_solver = tq.Solver(p.stack, **kw)
    reference = tq.Solver(p.stack, solver="daqp", **kw)
    q = tq.JointSpaceConfiguration(p.q)
    for step in range(3):
        g = gather(p.stack, p.constraints, p.limits, q)
        v_ref, error = _solve_or_error(reference, q, DT)
        v, kernel_error = _solve_or_error(kernel_solver, q, DT)
        if error is not None:
            assert kernel_error is not None and str(kernel_error) == str(error)
            return
        assert kernel_error is None, kernel_error
        res, ref = kernel_solver.last_result, reference.last_result
        assert res.fallback is None and res.backend == "kernel"
        assert_hard_rows_hold(g, v, f"step {step}")
        separated = well_separated(g, EPS)
        if separated:
            assert [(lv.rank, lv.freedom) for lv in res.levels] == [
                (lv.rank, lv.freedom) for lv in ref.levels
            ]
        if res.qp_calls == 0 and ref.qp_calls == 0:
            np.testing.assert_allclose(v, v_ref, rtol=0, atol=1e-9 * (1 + np.max(np.abs(v_ref))))
        elif "damping" not in options and separated:
            assert_level_optimal(g, v, LEVEL_RTOL, f"step {step}")
        q.integrate_inplace(v, DT)


def test_level_optimality_check_can_fail():
    """The check rejects a velocity that is not lexicographic (the weighted QP's)."""
    p = joint_problem(4, 6, ("eq", "eq", "eq"), "none", 100.0, rank_drop=False)
    g = gather(p.stack, [], p.limits, p.q)
    v_lex = tq.solve(p.stack, p.q, DT, limits=p.limits)
    v_weighted = tq.solve(p.stack, p.q, DT, method="weighted", limits=p.limits)
    assert_level_optimal(g, v_lex, LEVEL_RTOL)
    with pytest.raises(AssertionError, match="level"):
        assert_level_optimal(g, v_weighted, LEVEL_RTOL)
    opt = level_optimality(g, v_weighted)
    assert opt.worst_gap()[1] > 1e-3


@_ci
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(2, 9),
    reach=st.sampled_from([0.02, 0.3, 1.0]),
)
def test_cascade_matches_reference_on_planar_chains(seed, n, reach):
    _, cfg, stack, limits, _ = planar_problem(seed, n, reach)
    run_pair(stack, cfg, limits, [], 4, what=f"planar_problem({seed}, {n}, {reach})")


#: planar_problem(seed, n, 1.0) draws whose first step puts every joint on its
#: velocity bound at level 1; the kernel's level-2 QP then calls its feasible QP
#: (x = 0 keeps every row) infeasible and the step falls back to daqp. Found by
#: sampling (about one draw in 600); which draws fail depends on rounding, so the
#: test asks that the kernel finish all of them.
DEGENERATE_VERTEX_DRAWS = [
    (1747827494, 9), (3141150535, 9), (3358977490, 10), (3753607078, 9), (865529194, 10),
    (129904131, 12), (2198741820, 12), (3336240696, 11), (801550552, 7), (2450416397, 6),
]  # fmt: skip


def test_kernel_finishes_level_qps_at_degenerate_vertices():
    unfinished = []
    for seed, n in DEGENERATE_VERTEX_DRAWS:
        _, cfg, stack, limits, _ = planar_problem(seed, n, 1.0)
        solver = tq.Solver(stack, limits=limits)
        v = solver.solve(cfg, DT)
        res = solver.last_result
        # the answer is right either way (the reference's, when the kernel gave up)
        assert_level_optimal(gather(stack, [], limits, cfg), v, LEVEL_RTOL)
        assert res.qp_calls > 0 and res.active
        if res.fallback is not None:
            unfinished.append((seed, n, res.fallback))
    assert not unfinished, unfinished


def test_cascade_planar_both_regimes():
    """Over a run, some states need no QP and some bind: both comparisons happen."""
    total = Tally()
    for seed in range(6):
        for reach in (0.01, 1.0):
            _, cfg, stack, limits, _ = planar_problem(seed, 4 + seed % 3, reach)
            t = run_pair(stack, cfg, limits, [], 4, what=f"planar {seed} {reach}")
            total.closed_form += t.closed_form
            total.binding += t.binding
            total.fallbacks += t.fallbacks
    assert total.closed_form >= 5 and total.binding >= 5, vars(total)
    assert total.fallbacks == 0, vars(total)


def test_cascade_panda_slow_and_jumping_target(panda):
    cfg, hand, stack, limits = panda_problem(panda)
    start = hand.target.copy()
    slow = run_pair(
        stack, cfg, limits, [], 8, before=lambda i: hand.set_target(moved(start, [0, 2e-3 * i, 0])),
        what="panda slow",
    )  # fmt: skip
    assert slow.closed_form >= 6 and slow.fallbacks == 0, vars(slow)
    cfg, hand, stack, limits = panda_problem(panda)
    start = hand.target.copy()
    far = moved(start, [0.15, 0.3, -0.2])
    jump = run_pair(
        stack, cfg, limits, [], 8, before=lambda i: hand.set_target(far), what="panda jump"
    )
    assert jump.binding >= 6 and jump.fallbacks == 0, vars(jump)


@_ci
@given(seed=st.integers(0, 2**32 - 1), scale=st.sampled_from([0.005, 0.05, 0.3]))
def test_cascade_panda_random_targets(panda, seed, scale):
    rng = np.random.default_rng(seed)
    cfg, hand, stack, limits = panda_problem(panda)
    q = rng.uniform(panda.model.lowerPositionLimit, panda.model.upperPositionLimit)
    cfg = tq.Configuration(panda, 0.7 * q + 0.3 * panda.q0)
    target = moved(cfg.get_transform_frame_to_world("panda_hand"), scale * rng.standard_normal(3))
    hand.set_target(target)
    stack.levels[1].tasks[0].set_target(cfg.q + scale * rng.standard_normal(cfg.nq))
    run_pair(stack, cfg, limits, [], 3, what=f"panda seed={seed} scale={scale}")


@_ci
@given(seed=st.integers(0, 2**32 - 1), scale=st.sampled_from([0.002, 0.05]),
       soles_hard=st.booleans())  # fmt: skip
def test_cascade_talos_random_targets(talos, seed, scale, soles_hard):
    rng = np.random.default_rng(seed)
    cfg = talos_inside(talos) if rng.random() < 0.5 else tq.Configuration(talos)
    tasks = talos_tasks(cfg)
    for frame in ("gripper_left_base_link", "gripper_right_base_link"):
        tasks[frame].set_target(moved(tasks[frame].target, scale * rng.standard_normal(3)))
    tasks["com"].set_target(tasks["com"].target + 0.2 * scale * rng.standard_normal(3))
    constraints = [tasks[f] for f in ("left_sole_link", "right_sole_link")] if soles_hard else []
    stack = talos_stack(tasks, soles_as_level=not soles_hard)
    limits = [tq.ConfigurationLimit(gain=0.5), tq.VelocityLimit()]
    run_pair(stack, cfg, limits, constraints, 3, 0.005, what=f"talos seed={seed} scale={scale}")


@pytest.mark.parametrize("soles", ["level", "constraints"])
def test_cascade_talos_whole_body(talos, soles):
    """The benchmark's Talos stack; the soles as the first level or as hard constraints."""
    dt = 0.005
    total = Tally()
    for offset, steps in (([0.0, 2e-4, 2e-4], 4), ([0.1, 0.15, 0.1], 5)):
        cfg = tq.Configuration(talos)
        tasks = talos_tasks(cfg)
        as_level = soles == "level"
        constraints = [] if as_level else [tasks[f] for f in ("left_sole_link", "right_sole_link")]
        stack = talos_stack(tasks, soles_as_level=as_level)
        hand = tasks["gripper_left_base_link"]
        start = hand.target.copy()
        limits = [tq.ConfigurationLimit(gain=0.5), tq.VelocityLimit()]

        def before(i, h=hand, s=start, o=offset):
            h.set_target(moved(s, np.multiply(o, i + 1)))

        t = run_pair(stack, cfg, limits, constraints, steps, dt, before, f"talos {soles} {offset}")
        total.closed_form += t.closed_form
        total.binding += t.binding
        total.fallbacks += t.fallbacks
    assert total.closed_form >= 2 and total.binding >= 4 and total.fallbacks == 0, vars(total)


def test_talos_com_box_inequality_level(talos):
    """tasks/talos_whole_body.py's shape: soles hard, a CoM box as an inequality level."""
    dt = 0.005
    cfg = tq.Configuration(talos)
    tasks = talos_tasks(cfg)
    soles = [tasks[f] for f in ("left_sole_link", "right_sole_link")]
    com = cfg.get_com_in_world()
    half = np.array([0.02, 0.02, 0.05])
    box = tq.ComBoxTask(com - half, com + half, gain=0.5, cost=10.0)
    upper = [tasks["gripper_left_base_link"], tasks["gripper_right_base_link"], tasks["torso"]]
    stack = tq.Stack([[box], upper, [tasks["posture"]]])
    hand = tasks["gripper_left_base_link"]
    start = hand.target.copy()
    limits = [tq.ConfigurationLimit(gain=0.5), tq.VelocityLimit()]
    t = run_pair(
        stack, cfg, limits, soles, 6, dt,
        before=lambda i: hand.set_target(moved(start, [0.3, 0.2, -0.3])), what="talos com box",
    )  # fmt: skip
    assert t.binding >= 3 and t.fallbacks == 0, vars(t)


# ===================================================== 3. weighted
def _weighted_damping(g, damping):
    """The default λ = 1e-9 only where it leaves v well determined (else 1e-4)."""
    if damping is not None:
        return damping
    A = np.vstack([lv.A for lv in g.levels])
    s = np.linalg.svd(A, compute_uv=False) if A.shape[0] >= A.shape[1] else np.zeros(1)
    return None if s[-1] > 1e-2 * max(1.0, s[0]) else 1e-4


def _least_squares(g, lam):
    A = np.vstack([lv.A for lv in g.levels])
    b = np.concatenate([lv.b for lv in g.levels])
    return np.linalg.solve(A.T @ A + lam * np.eye(g.nv), A.T @ b)


def _strictly_inside(g, v, margin=1e-7):
    """v keeps every bound and inequality row (hard or of a level) with room to spare."""
    checks = [(v, g.lb, g.ub), (g.C @ v, g.l, g.u)]
    checks += [(lv.Ai @ v, lv.li, lv.ui) for lv in g.levels]
    return all(np.all(x > lo + margin) and np.all(x < hi - margin) for x, lo, hi in checks)


@_ci
@given(
    seed=st.integers(0, 2**32 - 1),
    nv=st.integers(2, 10),
    kinds=LEVEL_KINDS,
    hard=st.sampled_from(["none", "eq", "ineq", "both"]),
    v_max=st.sampled_from([0.05, 0.3, 100.0]),
    damping=st.sampled_from([None, 1e-4, 1e-2]),
)
def test_weighted_matches_reference_and_least_squares(seed, nv, kinds, hard, v_max, damping):
    p = joint_problem(seed, nv, tuple(kinds), hard, v_max)
    q = tq.JointSpaceConfiguration(p.q)
    lam = _weighted_damping(gather(p.stack, p.constraints, p.limits, q), damping)
    kw = {"method": "weighted", "limits": p.limits, "constraints": p.constraints, "damping": lam}
    kernel_solver = tq.Solver(p.stack, **kw)
    reference = tq.Solver(p.stack, solver="daqp", **kw)
    for _ in range(3):
        v = kernel_solver.solve(q, DT)
        v_ref = reference.solve(q, DT)
        res = kernel_solver.last_result
        assert res.backend == "kernel" and res.fallback is None
        np.testing.assert_allclose(v, v_ref, rtol=0, atol=1e-8 * (1.0 + np.max(np.abs(v_ref))))
        g = gather(p.stack, p.constraints, p.limits, q)
        assert_hard_rows_hold(g, v)
        v_ls = _least_squares(g, 1e-9 if lam is None else lam)
        if not p.constraints and _strictly_inside(g, v_ls):
            np.testing.assert_allclose(v, v_ls, rtol=0, atol=1e-8 * (1.0 + np.max(np.abs(v_ls))))
        q.integrate_inplace(v, DT)


def test_weighted_least_squares_check_happens():
    """The closed-form comparison above is not vacuous: wide limits, no hard rows."""
    hits = 0
    for seed in range(10):
        p = joint_problem(seed, 6, ("eq", "eq2", "posture"), "none", 100.0)
        q = tq.JointSpaceConfiguration(p.q)
        g = gather(p.stack, [], p.limits, q)
        v_ls = _least_squares(g, 1e-4)
        if _strictly_inside(g, v_ls):
            v = tq.solve(p.stack, q, DT, method="weighted", limits=p.limits, damping=1e-4)
            np.testing.assert_allclose(v, v_ls, rtol=0, atol=1e-8 * (1 + np.max(np.abs(v_ls))))
            hits += 1
    assert hits >= 5


@pytest.mark.parametrize("robot_name", ["panda", "talos"])
def test_weighted_robots_match_reference(robot_name, request):
    robot = request.getfixturevalue(robot_name)
    dt = 0.005
    if robot_name == "panda":
        cfg, hand, stack, limits = panda_problem(robot)
        stack = tq.Stack([[task for level in stack for task in level.tasks]])
    else:
        cfg = talos_inside(robot)
        tasks = talos_tasks(cfg)
        hand = tasks["gripper_left_base_link"]
        stack = tq.Stack([list(tasks.values())])
        limits = [tq.ConfigurationLimit(gain=0.5), tq.VelocityLimit()]
    start = hand.target.copy()
    kernel_solver = tq.Solver(stack, method="weighted", limits=limits)
    reference = tq.Solver(stack, method="weighted", solver="daqp", limits=limits)
    used_qp = closed = 0
    for i in range(10):
        hand.set_target(moved(start, [0.0, 1e-3 * i, 0.0] if i < 5 else [0.2, 0.3, -0.2]))
        v = kernel_solver.solve(cfg, dt)
        v_ref = reference.solve(cfg, dt)
        assert kernel_solver.last_result.fallback is None
        np.testing.assert_allclose(v, v_ref, rtol=0, atol=1e-8 * (1.0 + np.max(np.abs(v_ref))))
        g = gather(stack, [], limits, cfg, dt)
        assert_hard_rows_hold(g, v)
        v_ls = _least_squares(g, 1e-9)
        if _strictly_inside(g, v_ls):
            np.testing.assert_allclose(v, v_ls, rtol=0, atol=1e-8 * (1 + np.max(np.abs(v_ls))))
            closed += 1
        used_qp += kernel_solver.last_result.qp_calls
        cfg.integrate_inplace(v, dt)
    assert used_qp >= 3 and closed >= 3, (used_qp, closed)


# ================================================= 4. custom Python tasks
class PullTask(tq.Task):
    """Error-feedback task written against compute_error / compute_jacobian only."""

    def __init__(self, M, target, cost, gain=0.5):
        super().__init__(cost=cost, gain=gain, name="pull")
        self.M, self.target = M, target

    def compute_error(self, configuration):
        q = configuration.q
        return self.M @ q + 0.1 * np.sin(q[: self.M.shape[0]]) - self.target

    def compute_jacobian(self, configuration):
        q = configuration.q
        J = self.M.copy()
        m = self.M.shape[0]
        J[:, :m] += np.diag(0.1 * np.cos(q[:m]))
        return J


class PullWithFeedforward(PullTask):
    def compute_feedforward(self, configuration):
        return 0.3 * np.ones(self.M.shape[0])


class RowsTask(tq.Task):
    """A task that writes its rows itself (compute_rows), depending on q, fresh arrays."""

    def __init__(self, M):
        super().__init__(name="rows")
        self.M = M

    def compute_error(self, configuration):  # unused: compute_rows is overridden
        raise NotImplementedError

    def compute_jacobian(self, configuration):
        raise NotImplementedError

    def compute_rows(self, configuration, dt):
        q = configuration.q
        A = self.M * (1.0 + 0.5 * np.cos(q))[None, :]
        cost = 1.0 + np.abs(q[: self.M.shape[0]])
        return TaskRows(A, np.tanh(q[: self.M.shape[0]]) * 5.0, cost, self.name)


class BandTask(InequalityTask):
    """An inequality task whose band moves with q."""

    def __init__(self, M):
        super().__init__(name="band")
        self.M = M

    def compute_inequality(self, configuration, dt):
        q = configuration.q
        m = self.M.shape[0]
        lower = -0.05 + 0.1 * q[:m]
        upper = np.where(np.arange(m) % 2 == 0, lower + 0.1, np.inf)
        return InequalityRows(self.M, lower, upper, np.ones(m), self.name)


def _custom_stack(seed: int, nv: int):
    rng = np.random.default_rng(seed)
    pull = PullTask(rng.standard_normal((3, nv)), 2.0 * rng.standard_normal(3), [1.0, 0.0, 2.0])
    ff = PullWithFeedforward(rng.standard_normal((2, nv)), rng.standard_normal(2), 1.5)
    rows = RowsTask(rng.standard_normal((2, nv)))
    band = BandTask(rng.standard_normal((2, nv)))
    posture = tq.PostureTask(target=rng.uniform(-1, 1, nv), cost=0.2)
    return tq.Stack([[pull], [rows, band], [ff], [posture]])


@pytest.mark.parametrize("seed", range(4))
def test_custom_tasks_run_on_the_kernel(seed):
    nv = 7
    stack = _custom_stack(seed, nv)
    lim = np.full(nv, 1.5)
    limits = [tq.ConfigurationLimit(gain=0.5, q_min=-lim, q_max=lim), tq.VelocityLimit(v_max=lim)]
    t = run_pair(stack, np.zeros(nv), limits, [], 8, what=f"custom {seed}")
    assert t.binding + t.closed_form >= 6 and t.fallbacks == 0, vars(t)
    # the layout's blocks (error-feedback rows for PullTask, compute_rows for RowsTask) hold
    # what the Python gathering gives at another state
    solver = tq.Solver(stack, limits=limits)
    cfg = tq.JointSpaceConfiguration(np.full(nv, 0.1))
    solver.solve(cfg, DT)
    layout = solver.layout
    for k, level in enumerate(stack):
        A, b = layout.level(k).weighted
        A_ref, b_ref, _ = level_equality_rows(level, cfg, DT)
        np.testing.assert_allclose(A, A_ref, rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(b, b_ref, rtol=1e-13, atol=1e-13)


class BrokenTask(tq.Task):
    """Rows that go bad once q[0] passes 0.015: NaN, or a Jacobian with a column too many."""

    def __init__(self, nv, how):
        super().__init__(name=f"broken_{how}")
        self.nv, self.how = nv, how

    def compute_error(self, configuration):
        q = configuration.q
        if self.how == "nan" and q[0] > 0.015:
            return np.full(2, np.nan)
        return q[:2] - 1.0

    def compute_jacobian(self, configuration):
        extra = int(self.how == "shape" and configuration.q[0] > 0.015)
        return np.eye(2, self.nv + extra)


@pytest.mark.parametrize("method", ["lexicographic", "weighted"])
@pytest.mark.parametrize("how", ["nan", "shape"])
def test_bad_task_rows_raise_as_the_reference(how, method):
    from taskqp.exceptions import NonFiniteError, ShapeError

    nv = 4
    errors = {}
    for solver in (None, "daqp"):
        stack = tq.Stack([[BrokenTask(nv, how)], [tq.PostureTask(target=np.ones(nv), cost=0.1)]])
        s = tq.Solver(stack, method=method, solver=solver)
        q = tq.JointSpaceConfiguration(np.zeros(nv))
        with pytest.raises(NonFiniteError if how == "nan" else ShapeError) as info:
            for _ in range(5):
                q.integrate_inplace(s.solve(q, DT) * 0.0 + 1.0, DT)
        errors[solver] = str(info.value)
    assert errors[None] == errors["daqp"]
    assert f"broken_{how}" in errors[None]


def test_acceleration_limit_on_the_kernel_path():
    """AccelerationLimit remembers the previous velocity: each solver has its own limits."""
    rng = np.random.default_rng(8)
    nv = 5
    stack = tq.Stack(
        [[tq.LinearTask(rng.standard_normal((2, nv)), [5.0, -3.0])],
         [tq.PostureTask(target=np.ones(nv), cost=0.1)]]
    )  # fmt: skip

    def limits():
        return [tq.VelocityLimit(v_max=np.full(nv, 1.0)), tq.AccelerationLimit(np.full(nv, 20.0))]

    kernel_limits, reference_limits = limits(), limits()
    kernel_solver = tq.Solver(stack, limits=kernel_limits)
    reference = tq.Solver(stack, solver="daqp", limits=reference_limits)
    q = tq.JointSpaceConfiguration(np.zeros(nv))
    previous = np.zeros(nv)
    binding = 0
    for _ in range(6):
        g = gather(stack, [], kernel_limits, q)  # before the solve: it moves `previous`
        v = kernel_solver.solve(q, DT)
        v_ref = reference.solve(q, DT)
        assert kernel_solver.last_result.fallback is None
        assert np.all(np.abs(v - previous) <= 20.0 * DT + 1e-9)  # the acceleration bound
        assert_level_optimal(g, v, LEVEL_RTOL)
        binding += kernel_solver.last_result.qp_calls > 0
        np.testing.assert_allclose(v, v_ref, rtol=0, atol=1e-8)  # unique here: full-rank levels
        previous = v
        q.integrate_inplace(v, DT)
    assert binding >= 4


class BufferedRowsTask(RowsTask):
    """Like RowsTask, but the cost vector is one writable buffer refilled every step.

    Nothing forbids this: ``problem/rows.py`` documents that "a writable
    vector a subclass supplies is looked at afresh every step", and the Python
    formulations do so.
    """

    def __init__(self, M):
        super().__init__(M)
        self._cost = np.ones(M.shape[0])

    def compute_rows(self, configuration, dt):
        rows = super().compute_rows(configuration, dt)
        self._cost[:] = rows.cost  # the same array object, new values
        return TaskRows(rows.A, rows.b, self._cost, self.name)


@pytest.mark.parametrize("method", ["lexicographic", "weighted"])
def test_custom_task_refilling_its_cost_buffer(method):
    rng = np.random.default_rng(1)
    nv = 6
    stack = tq.Stack(
        [[BufferedRowsTask(rng.standard_normal((3, nv))),
          tq.LinearTask(rng.standard_normal((4, nv)), rng.standard_normal(4))]]
    )  # fmt: skip
    kernel_solver = tq.Solver(stack, method=method)
    reference = tq.Solver(stack, method=method, solver="daqp")
    q = tq.JointSpaceConfiguration(np.zeros(nv))
    for _ in range(3):
        v, v_ref = kernel_solver.solve(q, DT), reference.solve(q, DT)
        assert kernel_solver.last_result.qp_calls == reference.last_result.qp_calls == 0
        np.testing.assert_allclose(v, v_ref, rtol=0, atol=1e-9 * (1 + np.max(np.abs(v_ref))))
        q.integrate_inplace(v + 1.0, DT)  # move, so that the costs change


# ================================================= 5. backends stay swappable
@pytest.mark.parametrize("method", ["lexicographic", "weighted"])
@pytest.mark.parametrize("solver", ["quadprog", "proxqp", "osqp"])
def test_python_backends_named_and_agree_with_kernel(solver, method):
    p = joint_problem(11, 8, ("eq", "ineq", "eq2", "eq"), "both", 0.2, rank_drop=False)
    kw = {"damping": 1e-4} if method == "weighted" else {}
    kernel_solver = tq.Solver(p.stack, method=method, limits=p.limits, constraints=p.constraints,
                              **kw)  # fmt: skip
    other = tq.Solver(p.stack, method=method, solver=solver, limits=p.limits,
                      constraints=p.constraints, **kw)  # fmt: skip
    q = tq.JointSpaceConfiguration(p.q)
    v = kernel_solver.solve(q, DT)
    v_other = other.solve(q, DT)
    assert kernel_solver.last_result.backend == "kernel"
    assert solver in other.last_result.backend
    assert kernel_solver.last_result.active, "the test means the limits to bind"
    tol = 1e-7 if solver == "quadprog" else 1e-5
    np.testing.assert_allclose(v_other, v, rtol=0, atol=tol * (1.0 + np.max(np.abs(v))))
    res = [lv.residual for lv in kernel_solver.last_result.levels]
    np.testing.assert_allclose(
        [lv.residual for lv in other.last_result.levels], res, rtol=0, atol=tol * (1 + max(res))
    )


# ======================================================== 6. the fallback
def test_singular_level_hessian_falls_back_to_the_reference():
    """regularization=0 leaves the directions a binding level does not fix without curvature."""
    p = joint_problem(5, 7, ("eq", "eq"), "none", 0.05, rank_drop=False)
    limits = p.limits
    kernel_solver = tq.Solver(p.stack, limits=limits, regularization=0.0)
    reference = tq.Solver(p.stack, solver="daqp", limits=limits, regularization=0.0)
    q = tq.JointSpaceConfiguration(p.q)
    v = kernel_solver.solve(q, DT)
    v_ref = reference.solve(q, DT)
    res = kernel_solver.last_result
    assert res.fallback is not None and res.fallback.startswith("daqp")
    assert "positive definite" in res.fallback
    assert res.backend == "daqp"
    assert kernel_solver._impl.fallback_steps == 1
    np.testing.assert_allclose(v, v_ref, rtol=0, atol=1e-12)
    assert_hard_rows_hold(gather(p.stack, [], limits, q), v)
    # with the default regularisation the kernel finishes the same step itself
    default = tq.Solver(p.stack, limits=limits)
    default.solve(q, DT)
    assert default.last_result.fallback is None and default.last_result.qp_calls > 0


def _conflict():
    c1 = tq.LinearTask(np.array([[1.0, 0, 0]]), [1.0], name="left_contact")
    c2 = tq.LinearTask(np.array([[1.0, 0, 0]]), [-1.0], name="right_contact")
    return tq.Stack([[tq.LinearTask(np.eye(3), np.zeros(3))]]), [c1, c2]


@pytest.mark.parametrize("method", ["lexicographic", "weighted"])
def test_conflicting_constraints_raise_named_as_the_reference(method):
    stack, constraints = _conflict()
    errors = {}
    for solver in (None, "daqp"):
        with pytest.raises(InfeasibleError) as info:
            tq.solve(stack, np.zeros(3), DT, method=method, solver=solver, constraints=constraints)
        errors[solver] = info.value
    for name in ("left_contact", "right_contact"):
        assert name in str(errors[None])
    assert str(errors[None]) == str(errors["daqp"])
    if method == "lexicographic":
        assert errors[None].conflicting and errors[None].conflicting == errors["daqp"].conflicting


def test_constraint_against_limits_raises_or_softens_as_the_reference():
    stack = tq.Stack([[tq.LinearTask(np.eye(3), np.zeros(3))]])
    far = tq.LinearTask(np.array([[1.0, 0, 0]]), [5.0], name="reach_far")
    limits = [tq.VelocityLimit(v_max=np.ones(3))]
    with pytest.raises(InfeasibleError, match="reach_far"):
        tq.solve(stack, np.zeros(3), DT, limits=limits, constraints=[far])
    solver = tq.Solver(stack, limits=limits, constraints=[far], on_infeasible="soften")
    v = solver.solve(np.zeros(3), DT)
    assert solver.last_result.backend == "kernel" and solver.last_result.fallback is None
    v_ref = tq.solve(stack, np.zeros(3), DT, solver="daqp", limits=limits, constraints=[far],
                     on_infeasible="soften")  # fmt: skip
    np.testing.assert_allclose(v, v_ref, atol=1e-9)
    np.testing.assert_allclose(v, [1.0, 0.0, 0.0], atol=1e-9)  # as close as the limit allows


# ================================================= 7. without the kernel
@pytest.fixture
def no_kernel(monkeypatch):
    monkeypatch.setattr(taskqp.kernel, "_extension", None)
    monkeypatch.setattr(taskqp.kernel, "_warned", False)


@pytest.mark.parametrize("method", ["lexicographic", "weighted"])
def test_default_without_kernel_warns_and_solves(no_kernel, method):
    p = joint_problem(3, 6, ("eq", "ineq", "eq2"), "eq", 0.2)
    kw = {"method": method, "limits": p.limits, "constraints": p.constraints}
    with pytest.warns(taskqp.kernel.KernelMissingWarning, match="pip install"):
        solver = tq.Solver(p.stack, **kw)
    v = solver.solve(p.q, DT)
    assert solver.last_result.backend == "daqp"
    v_ref = tq.Solver(p.stack, solver="daqp", **kw).solve(p.q, DT)
    np.testing.assert_allclose(v, v_ref, rtol=0, atol=1e-12)
    with warnings.catch_warnings():  # once per process, not on every solver
        warnings.simplefilter("error", taskqp.kernel.KernelMissingWarning)
        tq.Solver(p.stack, **kw).solve(p.q, DT)


def test_kernel_by_name_without_kernel_says_how_to_build(no_kernel):
    stack = tq.Stack([[tq.LinearTask(np.eye(2), np.ones(2))]])
    with pytest.raises(UnsupportedError, match=r"pip install") as info:
        tq.Solver(stack, solver="kernel")
    assert "C++17" in str(info.value) and "solver='daqp'" in str(info.value)


def test_kernel_by_name_with_kernel():
    stack = tq.Stack([[tq.LinearTask(np.eye(2), np.ones(2))]])
    solver = tq.Solver(stack, solver="kernel")
    np.testing.assert_allclose(solver.solve(np.zeros(2), DT), [1.0, 1.0])
    assert solver.last_result.backend == "kernel"


# ============================================================ 8. the layout
def _assert_layout_matches(solver, stack, constraints, cfg, dt):
    layout = solver.layout
    assert layout.levels == len(stack)
    for k, level in enumerate(stack):
        view = layout.level(k)
        A, b = view.weighted
        A_ref, b_ref, _ = level_equality_rows(level, cfg, dt)
        assert A.shape == A_ref.shape, (k, A.shape, A_ref.shape)
        np.testing.assert_allclose(A, A_ref, rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(b, b_ref, rtol=1e-13, atol=1e-12)
        ineq = [t.compute_bounds(cfg, dt) for t in level.tasks if t.is_inequality]
        if ineq:
            np.testing.assert_array_equal(view.Ai, np.vstack([r.A for r in ineq]))
            np.testing.assert_array_equal(view.lower, np.concatenate([r.lower for r in ineq]))
            np.testing.assert_array_equal(view.upper, np.concatenate([r.upper for r in ineq]))
        else:
            assert view.Ai.shape[0] == 0
    g = gather(stack, constraints, solver.limits, cfg, dt)
    np.testing.assert_allclose(layout.E, g.E, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(layout.d, g.d, rtol=1e-13, atol=1e-12)
    np.testing.assert_array_equal(layout.lb, g.lb)
    np.testing.assert_array_equal(layout.ub, g.ub)


def test_layout_holds_the_gathered_rows(talos):
    dt = 0.005
    cfg = tq.Configuration(talos)
    tasks = talos_tasks(cfg)
    soles = [tasks[f] for f in ("left_sole_link", "right_sole_link")]
    com = cfg.get_com_in_world()
    box = tq.ComBoxTask(com - 0.02, com + 0.02, cost=10.0)
    upper = [tasks["gripper_left_base_link"], tasks["gripper_right_base_link"], tasks["base"],
             tasks["torso"]]  # fmt: skip
    stack = tq.Stack([[tasks["com"], box], upper, [tasks["posture"]]])
    limits = [tq.ConfigurationLimit(gain=0.5), tq.VelocityLimit()]
    solver = tq.Solver(stack, limits=limits, constraints=soles)
    hand = tasks["gripper_left_base_link"]
    start = hand.target.copy()
    for i in range(3):
        hand.set_target(moved(start, [0.01 * i, 0.02 * i, 0.0]))
        v = solver.solve(cfg, dt)
        _assert_layout_matches(solver, stack, soles, cfg, dt)
        cfg.integrate_inplace(v, dt)
    # base and torso have position_cost 0: their three linear rows have no block
    assert solver.layout.level(1).A.shape[0] == 6 + 6 + 3 + 3


def test_zero_cost_rows_recompile_the_layout(panda):
    cfg, hand, stack, limits = panda_problem(panda)
    start = hand.target.copy()
    kernel_solver = tq.Solver(stack, limits=limits)
    reference = Reference(stack, limits=limits)
    tally = Tally()
    rows = []
    changes = [
        lambda: None,
        lambda: hand.set_orientation_cost(0.0),  # three rows switch off: a new layout
        lambda: hand.set_position_cost([2.0, 0.5, 1.0]),  # same rows, new costs
        lambda: hand.set_orientation_cost([0.0, 0.7, 0.0]),  # one row back on
        lambda: hand.set_orientation_cost(1.0),
    ]
    for i, change in enumerate(changes):
        change()
        hand.set_target(moved(start, [0.0, 2e-3 * i, 1e-3 * i]))
        v = compare_step(stack, cfg, limits, [], kernel_solver, reference, DT, tally, f"change {i}")
        _assert_layout_matches(kernel_solver, stack, [], cfg, DT)
        rows.append(kernel_solver.layout.level(0).A.shape[0])
        cfg.integrate_inplace(v, DT)
    assert rows == [6, 3, 3, 4, 6]
    assert tally.closed_form == len(changes)


def test_violation_helper():
    """The helper every check above relies on: 0 inside, the distance outside, inf sides free."""
    lo = np.array([0.0, -np.inf, 1.0])
    hi = np.array([1.0, 2.0, np.inf])
    np.testing.assert_array_equal(violation(np.array([0.5, 3.0, -1.0]), lo, hi), [0.0, 1.0, 2.0])


def test_a_new_robot_gets_a_new_layout_and_the_kernel_reads_it():
    """One solver, two robots with the same nv: each model gets its own layout, the kernel
    is bound again to the new buffers, and every answer equals the reference's."""
    robot_a = tq.Robot.planar(n_links=4, link_length=0.4)
    robot_b = tq.Robot.planar(n_links=4, link_length=0.7)
    task = tq.FrameTask("end_effector", position_cost=1.0, orientation_cost=0.0)
    stack = tq.Stack([[task], [tq.PostureTask(cost=0.1)]])
    solver = tq.Solver(stack, limits=[tq.VelocityLimit()])
    generations = []
    for robot in (robot_a, robot_b, robot_a):
        cfg = tq.Configuration(robot, np.full(4, 0.3))
        target = cfg.get_transform_frame_to_world("end_effector")
        target.translation += np.array([0.05, -0.05, 0.0])
        task.set_target(target)
        v = solver.solve(cfg, DT)
        reference = tq.Solver(stack, solver="daqp", limits=[tq.VelocityLimit()]).solve(cfg, DT)
        np.testing.assert_allclose(v, reference, atol=1e-9)
        generations.append(solver.layout.generation)
    assert len(set(generations)) == 3  # a new layout each time the model changes


def test_no_reference_where_the_reference_breaks_a_side():
    """A dev-profile draw: the full-space reference (quadprog, DAQP) breaks a box side
    that holds with equality by 7.6e-8, and gains 5e-3 on level 3 by it (a degenerate
    vertex, multiplier ~1e5). Such an answer is not a reference: the level is left
    uncompared (and recorded), while the kernel still keeps every side and equals the
    Python cascade's levels."""
    p = joint_problem(1307, 10, ("eq", "eq", "eq2"), "both", 0.3, True)
    before = len(UNRELIABLE_REFERENCES)
    run_pair(p.stack, p.q, p.limits, p.constraints, 1, what=f"joint_problem{p.params}")
    assert len(UNRELIABLE_REFERENCES) > before
    kernel = tq.Solver(p.stack, limits=p.limits, constraints=p.constraints)
    python = tq.Solver(p.stack, solver="daqp", limits=p.limits, constraints=p.constraints)
    kernel.solve(p.q, DT)
    python.solve(p.q, DT)
    for a, b in zip(kernel.last_result.levels, python.last_result.levels, strict=True):
        assert abs(a.residual - b.residual) <= 1e-7 * (1 + b.residual)
