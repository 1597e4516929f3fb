"""Saturation in the Null Space (``method="sns"``): the closed form, inside the velocity box.

Flacco, De Luca and Khatib extend the recursion of ``method="nullspace"`` with
hard joint bounds (ICRA 2012; the multi-task version with task scaling, IROS
2012; T-RO 2015). Level k looks for ``v = v_{k−1} + δ`` with ``δ`` in the
freedom ``range(P)`` the levels above leave. A set S of the level's joints is
*saturated*: held at a bound ``c_S`` and removed from the level's null space,

    δ₁ = (E_S P)⁺ (c_S − v_{k−1,S}),           P_S = P − (E_S P)⁺ (E_S P)
    v(s) = v_{k−1} + δ₁ + (A_k P_S)⁺ (s r − A_k δ₁),   r = b_k − A_k v_{k−1}

(``E_S`` picks the rows S of the identity; with S empty this is exactly the
closed form's increment). ``v(s) = b₀ + s a`` is affine in the task scale s.
Starting from s = 0 (``v = v_{k−1}``, inside the box), s grows until a free
joint reaches its bound (the papers' *most critical joint*: of those that
overshoot at s = 1, the one whose bound comes first): that joint is saturated
and the level solved again. The scale stops short of 1 when saturating would
take a direction from the level's rows (``rank(A_k P_S)`` drops): no feasible
saturation set does the whole task, and the level keeps the largest scale it
reached. With ``optimal=True`` (default) a saturated joint is also released
when its multiplier changes sign, and a joint whose saturation would take a
direction from the level is swapped for one held earlier whose bound it then
implies (the optimal SNS of T-RO 2015, written here as a continuation in s):
for a single level this traces the minimum-norm solution of the
box-constrained problem as s grows, so the answer is *max s, then min ‖δ‖*
under the box. ``optimal=False`` is the basic SNS, which only saturates.

The levels below keep each level's task value and its saturated joints
(``P ← P_S − (A_k P_S)⁺ (A_k P_S)`` with the level's final set S): a joint a
level held at a bound stays there for the levels below, as in the multi-task
SNS, whose lower tasks see only the joints still free.
Pseudoinverses are truncated at ``eps`` (and the task increment damped with
``damping``), as the closed form's. The freedom is kept as an orthonormal
basis ``Z`` (``P = Z Zᵀ``): ``(A P)⁺ = Z (A Z)⁺`` has the same singular values
and is the same matrix, but the SVDs of the lower levels are of ``A Z``, with as
many columns as the freedom left rather than nv.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._lapack import lapack
from ..configuration import AnyConfiguration
from ..exceptions import InfeasibleError, UnsupportedError
from ..linalg import DEFAULT_EPS, _check_eps, damped_pinv, svd
from ..problem.hard import _joint_names
from ..problem.layout import ProblemLayout, fill_layout
from .result import SolveResult
from .sns_report import SnsLevelReport
from .spec import FormulationSpec

#: Scale below 1 by more than this counts as "the hard constraints could not hold".
HARD_SCALE_TOLERANCE = 1e-9


@dataclass
class LevelSaturation:
    """The answer of :func:`saturate_level`.

    Attributes:
        v: The velocity after the level (nv; rad/s or m/s).
        scale: The task scale reached, in [0, 1].
        saturated: Tangent indices held at a bound, in order saturated.
        sides: +1 (upper bound) or −1 (lower), one per saturated joint.
        rank: Directions of the level's rows in the freedom left (truncated).
        events: Saturations and releases done.
        capped: True if the search stopped at its event cap (the velocity still
            keeps the box; the scale may be below what the level could reach).
        below: Orthonormal basis (n x r) of the freedom left to the levels below:
            this level's rows and saturated joints kept.
    """

    v: np.ndarray
    scale: float
    saturated: list[int] = field(default_factory=list)
    sides: list[int] = field(default_factory=list)
    rank: int = 0
    events: int = 0
    capped: bool = False
    below: np.ndarray | None = None


@dataclass
class _SetSolution:
    """``v(s) = b0 + s a`` for one saturation set, and its multipliers ``mu0 + s mu1``.

    ``below`` is an orthonormal basis of what the set and the level's rows leave free.
    """

    a: np.ndarray
    b0: np.ndarray
    rank: int
    mu0: np.ndarray
    mu1: np.ndarray
    below: np.ndarray


def _split(M: np.ndarray, eps: float) -> tuple[np.ndarray, int, np.ndarray]:
    """``(M⁺, rank, N)``: the truncated inverse and rank of M, and an orthonormal basis N
    of the directions (of M's columns) it does not retain, as :mod:`taskqp.linalg` makes them.

    The matrices here are made by this module from checked rows, so the SVD is
    called without truncated_svd's input checks.
    """
    m, r = M.shape
    if M.size == 0:
        return np.zeros((r, m)), 0, np.eye(r)
    U, S, V = svd(M, full_matrices=True)
    p = int(np.count_nonzero(S > eps))
    return (V[:, :p] / S[:p]) @ U[:, :p].T, p, V[:, p:]


def _solve_set(
    A: np.ndarray,
    r: np.ndarray,
    v_prev: np.ndarray,
    Z: np.ndarray,
    sat: list[int],
    values: np.ndarray,
    eps: float,
    damping: float,
    multipliers: bool,
    need: int,
) -> _SetSolution | None:
    """The level solved with ``sat`` held at ``values``; None if that set cannot be realised.

    ``Z`` is an orthonormal basis of the freedom (``P = Z Zᵀ``). A set cannot be
    realised when its joints cannot be moved independently in ``range(Z)`` or
    when holding them costs the level's rows a direction (rank below ``need``).
    """
    n = v_prev.size
    if sat:
        ZS = Z[sat, :]  # E_S P = Z_S Zᵀ, so (E_S P)⁺ = Z Z_S⁺
        ZSp, k, Y = _split(ZS, eps)
        if k < len(sat):
            return None
        d1 = Z @ (ZSp @ (values - v_prev[sat]))
        Zs = Z @ Y  # P_S = Zs Zsᵀ
    else:
        ZSp = np.zeros((Z.shape[1], 0))
        d1 = np.zeros(n)
        Zs = Z
    M = A @ Zs
    Mp, rank, Y2 = _split(M, eps)  # (A P_S)⁺ = Zs Mp
    if rank < need:
        return None
    inc = damped_pinv(M, damping) if damping > 0.0 else Mp
    a = Zs @ (inc @ r)
    b0 = v_prev + d1 - Zs @ (inc @ (A @ d1)) if sat else v_prev.copy()
    mu0 = mu1 = np.zeros(len(sat))
    if multipliers and sat:
        # At the minimum-norm point δ = (E_S P)ᵀ μ + (A P)ᵀ λ (stationarity projected on
        # range(P)). δ₁ = (E_S P)ᵀ α and the task part Δ = (A P_S)ᵀ λ with
        # λ = ((A P_S)⁺)ᵀ Δ, and P_S Aᵀ = P Aᵀ − (E_S P)⁺ (E_S P) Aᵀ, so
        # μ = ((E_S P)⁺)ᵀ (δ₁ − Aᵀ λ): the held joints' multipliers from the factors
        # already made, affine in s.
        lam0 = -(Mp.T @ (Mp @ (A @ d1)))
        mu0 = ZSp.T @ (Z.T @ (d1 - A.T @ lam0))
        mu1 = -(ZSp.T @ (Z.T @ (A.T @ (Mp.T @ (Zs.T @ a)))))
    return _SetSolution(a, b0, rank, mu0, mu1, Zs @ Y2)


def saturate_level(
    A: np.ndarray,
    b: np.ndarray,
    v_prev: np.ndarray,
    Z: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    eps: float = DEFAULT_EPS,
    damping: float = 0.0,
    optimal: bool = True,
    max_events: int | None = None,
) -> LevelSaturation:
    """One level of SNS: the largest task scale, and the saturated joints, inside the box.

    Args:
        A, b: The level's weighted rows (``diag(c) A``, ``c ∘ b``).
        v_prev: The velocity of the levels above (inside ``[lower, upper]``).
        Z: Orthonormal basis (n x r) of the freedom the levels above leave.
        lower, upper: The velocity box (rad/s or m/s; ±inf where free).
        eps: Singular values at or below ``eps`` are not inverted.
        damping: λ of the damped task increment (0: truncated only).
        optimal: Release a saturated joint when its multiplier changes sign.
        max_events: Cap on saturations and releases (default ``4 nv + 8``).
    """
    n = v_prev.size
    r = b - A @ v_prev
    cap = 4 * n + 8 if max_events is None else int(max_events)
    sat: list[int] = []
    sides: list[int] = []

    def values(held: list[int] | None = None, signs: list[int] | None = None) -> np.ndarray:
        held, signs = (sat, sides) if held is None else (held, signs or [])
        pairs = zip(held, signs, strict=True)
        return np.array([upper[j] if sd > 0 else lower[j] for j, sd in pairs])

    sol = _solve_set(A, r, v_prev, Z, sat, values(), eps, damping, optimal, 0)
    assert sol is not None  # the empty set needs no rank
    need = sol.rank
    whole = sol.b0 + sol.a
    if bool((whole >= lower).all() and (whole <= upper).all()):
        # The closed form's own step keeps the box: nothing to saturate, nothing to scale.
        return LevelSaturation(whole, 1.0, [], [], sol.rank, 0, False, sol.below)
    s, events, capped = 0.0, 0, False
    free = np.ones(n, dtype=bool)
    while True:
        a, b0 = sol.a, sol.b0
        tiny = 1e-12 * max(1.0, float(np.abs(a).max(initial=0.0)))
        with np.errstate(divide="ignore", invalid="ignore"):
            t_up = np.where(free & (a > tiny), (upper - b0) / a, np.inf)
            t_lo = np.where(free & (a < -tiny), (lower - b0) / a, np.inf)
        t_hit = np.maximum(np.minimum(t_up, t_lo), s)  # rounding past a bound: now
        i = int(np.argmin(t_hit)) if n else 0
        s_next, release = (float(t_hit[i]), False) if n else (np.inf, False)
        if optimal and sat:
            sd = np.asarray(sides, dtype=float)
            g0, g1 = sd * sol.mu0, sd * sol.mu1  # ≤ 0 while the bound still pushes
            g_now = g0 + s * g1
            scale_g = 1e-12 * max(1.0, float(np.abs(g0).max()), float(np.abs(g1).max()))
            with np.errstate(divide="ignore", invalid="ignore"):
                t_rel = np.where(g1 > scale_g, -g0 / g1, np.inf)
            t_rel = np.where(g_now > scale_g, s, np.maximum(t_rel, s))
            j = int(np.argmin(t_rel))
            if t_rel[j] < s_next:
                s_next, release, i = float(t_rel[j]), True, j
        if s_next >= 1.0:
            s = 1.0
            break
        if events >= cap:
            capped = True
            s = s_next  # this set keeps the box up to here
            break
        events += 1
        s = s_next
        if release:
            joint = sat.pop(i)
            sides.pop(i)
            free[joint] = True
            sol = _solve_set(A, r, v_prev, Z, sat, values(), eps, damping, optimal, 0)
            assert sol is not None  # fewer held joints never lose a direction
            continue
        here = b0 + s * a
        sat.append(i)
        sides.append(1 if a[i] > 0 else -1)
        trial = _solve_set(A, r, v_prev, Z, sat, values(), eps, damping, optimal, need)
        free[i] = False
        if trial is None and optimal:
            trial = _swap(A, r, v_prev, Z, sat, sides, values, here, s, free, eps, damping, need)
        if trial is None:
            # No saturation set does more of the task: keep the scale reached.
            free[i] = True
            sat.pop()
            sides.pop()
            break
        sol = trial
    v = sol.b0 + s * sol.a
    return LevelSaturation(v, s, list(sat), list(sides), sol.rank, events, capped, sol.below)


def _swap(
    A: np.ndarray,
    r: np.ndarray,
    v_prev: np.ndarray,
    Z: np.ndarray,
    sat: list[int],
    sides: list[int],
    values: Any,
    here: np.ndarray,
    s: float,
    free: np.ndarray,
    eps: float,
    damping: float,
    need: int,
) -> _SetSolution | None:
    """The last joint of ``sat`` took a direction from the level: let another one go.

    Holding it makes the set dependent (its bound is implied by the others and
    the task), so some joint held earlier must leave the set for the scale to
    grow. It is the one whose set keeps the path where it is at ``s`` (``here``),
    moves the released joint back inside its bound, and keeps every multiplier's
    sign; none such means ``s`` is the largest scale the box allows (the LP's
    optimum). ``sat``, ``sides`` and ``free`` are updated in place on success.
    """
    tol = 1e-9 * (1.0 + float(np.abs(here).max(initial=0.0)))
    for pos in range(len(sat) - 1):
        held = sat[:pos] + sat[pos + 1 :]
        signs = sides[:pos] + sides[pos + 1 :]
        trial = _solve_set(A, r, v_prev, Z, held, values(held, signs), eps, damping, True, need)
        if trial is None:
            continue
        j = sat[pos]
        if np.abs(trial.b0 + s * trial.a - here).max(initial=0.0) > tol:
            continue
        if sides[pos] * trial.a[j] > 0.0:  # it would go on past its bound
            continue
        g = np.asarray(signs, dtype=float) * (trial.mu0 + s * trial.mu1)
        if g.size and g.max() > tol:
            continue
        sat[:], sides[:] = held, signs
        free[j] = True
        return trial
    return None


def _check_sns_stack(spec: FormulationSpec) -> None:
    """SNS takes equality levels and equality constraints; name what it cannot take."""
    for level in spec.stack:
        for task in level.tasks:
            if task.is_inequality:
                raise UnsupportedError(
                    f"method='sns' cannot honour the inequality task {task.name!r} (in "
                    f"{level.label}): Saturation in the Null Space saturates joint bounds "
                    "only. Use method='lexicographic' (or 'weighted') for inequality tasks"
                )
    for task in spec.constraints:
        if task.is_inequality:
            raise UnsupportedError(
                f"method='sns' cannot hold the inequality constraint {task.name!r}: it "
                "takes hard equality constraints (as its top level) and the velocity box "
                "of the limits. Use method='lexicographic' for hard inequality constraints"
            )


def make_sns(spec: FormulationSpec) -> SaturationInNullSpace:
    """The formulation of ``method="sns"``, with its options checked (solver.py's door)."""
    options = dict(spec.options)
    unknown = sorted(k for k in options if k != "optimal")
    if unknown or spec.backend_options:
        given = unknown + (["backend_options"] if spec.backend_options else [])
        raise UnsupportedError(
            f"method='sns' (closed form under limits) takes no option(s) {', '.join(given)}: "
            "it solves no QP. Its settings are eps=, damping= and optimal=True/False"
        )
    if spec.solver_name is not None:
        raise UnsupportedError(
            f"method='sns' solves no QP, so solver={spec.solver_name!r} is not used; drop "
            "solver=, or use method='lexicographic' to solve on that backend"
        )
    return SaturationInNullSpace(spec, optimal=bool(options.get("optimal", True)))


class SaturationInNullSpace:
    """Saturation in the Null Space kept by a :class:`~taskqp.Solver` (``method="sns"``).

    Args:
        spec: The stack, its limits (one velocity box), hard equality
            constraints (solved as a top level that must reach scale 1), ``eps``
            and ``damping`` (None: 0).
        optimal: Release saturated joints whose multiplier changes sign (the
            optimal SNS); False: the basic SNS, which only saturates.
    """

    method = "sns"

    def __init__(self, spec: FormulationSpec, optimal: bool = True) -> None:
        _check_sns_stack(spec)
        self.spec = spec
        self.optimal = bool(optimal)
        self.layout: ProblemLayout | None = None
        self.last_result: SolveResult | None = None
        self._names: tuple[Any, int, list[str]] | None = None
        lapack()  # scipy's LAPACK is imported here, not in the first control step

    def _joint_names(self, model: Any, nv: int) -> list[str]:
        """``joint3 (v[2])`` per tangent index, made once per model."""
        if self._names is None or self._names[0] is not model or self._names[1] != nv:
            self._names = (model, nv, _joint_names(model, nv))
        return self._names[2]

    def solve(self, configuration: AnyConfiguration, dt: float) -> np.ndarray:
        """Joint velocity (nv, rad/s or m/s) at ``configuration`` for control period ``dt`` (s)."""
        spec = self.spec
        eps = _check_eps(spec.eps)
        damping = float(spec.damping or 0.0)
        layout = self.layout = fill_layout(self.layout, spec, configuration, dt, kernel_rows=False)
        model = getattr(configuration, "model", None)
        nv = configuration.nv
        lower, upper = layout.lb.copy(), layout.ub.copy()
        names = self._joint_names(model, nv)
        # The recursion starts from v = 0; a joint whose box excludes 0 (outside its
        # position range) starts at the nearest side, as the limits' rule asks.
        v = np.minimum(np.maximum(np.zeros(nv), lower), upper)
        Z = np.eye(nv)  # the freedom left, as an orthonormal basis
        levels: list[tuple[str, np.ndarray, np.ndarray]] = []
        if layout.E.shape[0]:
            levels.append(("constraints", layout.E.copy(), layout.d.copy()))
        for k in range(layout.levels):
            rows = layout.level(k)
            A, b = rows.weighted
            levels.append((rows.label, A, b))
        reports: list[SnsLevelReport] = []
        for label, A, b in levels:
            report = SnsLevelReport(label)
            if A.shape[0]:
                out = saturate_level(A, b, v, Z, lower, upper, eps, damping, self.optimal)
                if label == "constraints" and out.scale < 1.0 - HARD_SCALE_TOLERANCE:
                    raise InfeasibleError(
                        "method='sns': the hard constraints cannot hold within the limits "
                        f"(they reach scale {out.scale:.3g} of 1 with joints "
                        f"{', '.join(names[j] for j in out.saturated) or 'none'} saturated). "
                        "Relax them or widen the limits; method='lexicographic' with "
                        "on_infeasible='soften' makes them a top soft level",
                        backend="sns",
                        status="infeasible",
                        level=0,
                    )
                v = out.v
                report.scale = out.scale
                report.saturated_indices = list(out.saturated)
                report.saturated = [names[j] for j in out.saturated]
                report.sides = ["upper" if sd > 0 else "lower" for sd in out.sides]
                report.events = out.events
                report.rank = out.rank
                assert out.below is not None
                Z = out.below
            report.freedom = Z.shape[1]
            reports.append(report)
        # Rounding of order 1e-16 past a side is put back: the box holds exactly.
        v = np.minimum(np.maximum(v, lower), upper)
        hard = layout.hard_set(model)
        result = SolveResult(v.copy(), self.method, "closed form", list(reports), 0, hard)
        for report, (_, A, b) in zip(reports, levels, strict=True):
            if A.shape[0]:
                report.defer_residual(A, b, result.v)
        self.last_result = result
        return v


def solve_sns(
    stack: Any,
    configuration: AnyConfiguration,
    dt: float,
    limits: Any = (),
    constraints: Any = (),
    eps: float = DEFAULT_EPS,
    damping: float = 0.0,
    optimal: bool = True,
) -> tuple[np.ndarray, SolveResult]:
    """One SNS step without a Solver: ``(v, result)`` (``v`` in rad/s or m/s).

    ``configuration`` may be a plain joint vector for a stack that needs no robot.
    """
    from ..configuration import as_configuration
    from ..stack import as_stack

    spec = FormulationSpec(as_stack(stack), tuple(limits), tuple(constraints), eps, damping)
    law = SaturationInNullSpace(spec, optimal)
    v = law.solve(as_configuration(configuration), dt)
    assert law.last_result is not None
    return v, law.last_result
