"""Helpers for your own tests: does the QP agree with the closed form?

>>> report = tq.testing.compare(stack, cfg, dt, limits=[tq.VelocityLimit()])
>>> print(report)                      # which limits are active, largest differences
>>> tq.testing.assert_closed_form_agrees(stack, cfg, dt, solvers=["daqp", "proxqp"])

References computed here, independently of the QP code path:

* lexicographic ⇔ the closed-form recursion (Siciliano–Slotine, same ``eps``),
  hard equality constraints as its first level;
* weighted ⇔ weighted least squares ``(Σ AᵢᵀWᵢAᵢ + λI)⁻¹ Σ AᵢᵀWᵢbᵢ``.

The QP side is solved with ``fast_path=False``, so the backend really solves
every level rather than returning the closed-form step.

With limits that bind, :func:`assert_sns_consistent` checks Saturation in the
Null Space (``method="sns"``) against the same references: the limits hold,
where nothing binds it is the closed form, and no level is better than the
lexicographic QP's at the first level where the two differ.

For a task of your own, :func:`jacobian_error` checks its Jacobian against
finite differences of its error.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ._validation import as_list
from .configuration import (
    AnyConfiguration,
    Configuration,
    JointSpaceConfiguration,
    as_configuration,
)
from .formulations.nullspace import solve_nullspace
from .formulations.weighted import DEFAULT_DAMPING
from .linalg import DEFAULT_EPS
from .problem.layout import ProblemLayout
from .stack import Stack, as_stack

if TYPE_CHECKING:
    from .solver import Solver


@dataclass
class Agreement:
    """One QP run compared with its closed-form reference."""

    method: str
    solver: str
    v: np.ndarray
    reference: np.ndarray
    active: list[str]
    tolerance: float

    @property
    def max_difference(self) -> float:
        """``max |v − v_ref|`` (rad/s)."""
        return float(np.max(np.abs(self.v - self.reference), initial=0.0))

    @property
    def worst_index(self) -> int:
        """Joint (tangent index) of the largest difference."""
        return int(np.argmax(np.abs(self.v - self.reference))) if self.v.size else -1

    @property
    def agrees(self) -> bool:
        """Within tolerance of the reference."""
        return self.max_difference <= self.tolerance


@dataclass
class Comparison:
    """Every requested (method, backend) against the closed form."""

    runs: list[Agreement] = field(default_factory=list)

    def __str__(self) -> str:
        lines = []
        for r in self.runs:
            state = "agrees" if r.agrees else "DIFFERS"
            act = f"; active: {', '.join(r.active[:6])}" if r.active else "; nothing active"
            lines.append(
                f"{r.method:13s} {r.solver:18s} {state}: max |Δv| = {r.max_difference:.2e} rad/s "
                f"at v[{r.worst_index}] (tolerance {r.tolerance:.0e}){act}"
            )
        return "\n".join(lines)


def weighted_least_squares(
    stack: Stack | Sequence,
    configuration: AnyConfiguration | Any,
    dt: float,
    damping: float = DEFAULT_DAMPING,
) -> np.ndarray:
    """``(Σ AᵢᵀWᵢAᵢ + λI)⁻¹ Σ AᵢᵀWᵢbᵢ`` over every equality task of the stack.

    ``configuration`` may be a plain joint vector ``q`` for a stack that needs no robot.
    """
    stack, configuration = as_stack(stack), as_configuration(configuration)
    # The rows the formulations read, each task's own (no kernel frame batch).
    layout = ProblemLayout(stack, (), (), configuration, dt, kernel_rows=False)
    layout.fill(configuration, dt)
    A = layout.A * layout.weights[:, None]
    b = layout.b * layout.weights
    return np.linalg.solve(A.T @ A + damping * np.eye(configuration.nv), A.T @ b)


def _tolerance(solver: Any, atol: float | None) -> float:
    if atol is not None:
        return atol
    backend = solver.backend
    return 1e-8 if backend.exact else max(1e-6, 1e3 * backend.tolerance)


def compare(
    stack: Stack | Sequence,
    configuration: AnyConfiguration | Any,
    dt: float,
    limits: Sequence[Any] | Any = None,
    constraints: Sequence[Any] | Any = None,
    methods: Sequence[str] = ("lexicographic", "weighted"),
    solvers: Sequence[str | None] = (None,),
    eps: float = DEFAULT_EPS,
    damping: float | None = None,
    atol: float | None = None,
    reference: str = "closed_form",
) -> Comparison:
    """Solve with each method and backend, and compare with a reference.

    Args:
        reference: ``"closed_form"`` (default; needs equality tasks only) or the
            name of an exact backend (``"quadprog"``, ``"daqp"``): then every run is
            compared with that backend's answer to the same problem, which also
            works with inequality tasks, limits and hard inequality constraints.
    """
    from .solver import Solver

    stack = as_stack(stack)
    cfg = as_configuration(configuration)
    # One limit or one task is a one-element list, as in tq.solve and tq.Solver.
    limits, constraints = as_list(limits), as_list(constraints)
    _require_closed_form_possible(stack, constraints, reference)

    def qp_solver(method: str, name: str | None) -> Solver:
        # fast_path=False: the backend must solve every level, not return the closed-form step.
        # project_constraints=False: the laws compared are velocity-level ones (the
        # projection's position-level correction is not part of either).
        return Solver(
            stack,
            method=method,
            solver=name,
            limits=limits,
            constraints=constraints,
            eps=eps,
            damping=damping,
            project_constraints=False,
            fast_path=False,
        )

    out = Comparison()
    for method in methods:
        if reference == "closed_form":
            reference_v = _closed_form(method, stack, constraints, cfg, dt, eps, damping)
        else:
            reference_v = qp_solver(method, reference).solve(cfg, dt)
        for name in solvers:
            out.runs.append(_agreement(method, qp_solver(method, name), cfg, dt, reference_v, atol))
    return out


def _require_closed_form_possible(stack: Stack, constraints: list[Any], reference: str) -> None:
    """Raise UnsupportedError for a closed-form reference to inequality tasks or constraints."""
    from .exceptions import UnsupportedError

    inequalities = [t.name for t in [*constraints, *stack.tasks] if t.is_inequality]
    if reference == "closed_form" and inequalities:
        raise UnsupportedError(
            f"no closed-form reference for inequality tasks ({', '.join(inequalities)}); "
            "pass reference='quadprog' (or another exact backend) to compare backends instead"
        )


def _closed_form(
    method: str,
    stack: Stack,
    constraints: list[Any],
    cfg: AnyConfiguration,
    dt: float,
    eps: float,
    damping: float | None,
) -> np.ndarray:
    """The closed-form velocity (rad/s) that ``method``'s QP should reproduce."""
    from .exceptions import UnsupportedError

    if method == "lexicographic":
        # Hard equality constraints are the recursion's first level.
        levels = ([list(constraints)] if constraints else []) + [list(lv.tasks) for lv in stack]
        return solve_nullspace(Stack(levels), cfg, dt, eps=eps)
    if method == "weighted":
        if constraints:
            raise UnsupportedError(
                "the weighted closed-form reference has no hard constraints; drop them or "
                "pass reference='quadprog' to compare backends instead"
            )
        lam = DEFAULT_DAMPING if damping is None else damping
        return weighted_least_squares(stack, cfg, dt, lam)
    raise UnsupportedError(
        f"no closed-form reference for method {method!r}: use 'lexicographic' or "
        "'weighted', or pass reference='quadprog'"
    )


def _agreement(
    method: str,
    solver: Solver,
    cfg: AnyConfiguration,
    dt: float,
    reference_v: np.ndarray,
    atol: float | None,
) -> Agreement:
    """Solve once with ``solver`` and record the run against ``reference_v``."""
    v = solver.solve(cfg, dt)
    res = solver.last_result
    return Agreement(
        method,
        solver.backend.name,
        v,
        reference_v,
        list(res.active) if res else [],
        _tolerance(solver, atol),
    )


def assert_closed_form_agrees(
    stack: Stack | Sequence,
    configuration: AnyConfiguration | Any,
    dt: float,
    require_inactive: bool = True,
    **options: Any,
) -> Comparison:
    """Assert every QP run equals its closed-form reference when nothing is active.

    ``options`` are those of :func:`compare` (limits, constraints, methods,
    solvers, eps, damping, atol). Runs with an active limit or hard inequality
    are not compared (the two laws legitimately differ there); with
    ``require_inactive=True`` (default) such a run fails the assertion instead,
    since the test meant to compare.

    Raises:
        AssertionError: with the largest difference, where, and what was active.
    """
    report = compare(stack, configuration, dt, **options)
    bad = [r for r in report.runs if (not r.active and not r.agrees)]
    blocked = [r for r in report.runs if r.active] if require_inactive else []
    if bad or blocked:
        raise AssertionError(
            "QP and closed form disagree"
            + (" (or a limit is active, so they need not agree)" if blocked else "")
            + ":\n"
            + str(report)
        )
    return report


def assert_backends_agree(
    stack: Stack | Sequence,
    configuration: AnyConfiguration | Any,
    dt: float,
    solvers: Sequence[str | None] | None = None,
    reference: str = "quadprog",
    **options: Any,
) -> Comparison:
    """Assert every backend's velocity equals an exact reference backend's, limits active or not.

    ``solvers``: None (default) runs every registered backend installed here
    (:func:`taskqp.backends.registry.registered_backends`: the compiled kernel,
    DAQP, ProxQP, OSQP and any registered with
    :func:`~taskqp.backends.register_backend`). ``options`` are those of
    :func:`compare`. Works for stacks the closed form cannot take (inequality
    tasks, hard inequality constraints). Where the QP's optimum is not unique
    in ``v`` (e.g. a weighted stack with no damping) backends may legitimately
    differ.

    Raises:
        AssertionError: with the largest difference and where.
    """
    if solvers is None:
        from .backends.registry import registered_backends

        solvers = [entry.name for entry in registered_backends()]
    report = compare(stack, configuration, dt, solvers=solvers, reference=reference, **options)
    bad = [r for r in report.runs if not r.agrees]
    if bad:
        raise AssertionError(f"backends disagree with {reference!r}:\n{report}")
    return report


def jacobian_error(task: Any, configuration: AnyConfiguration | Any, delta: float = 1e-6) -> float:
    """Largest entry of ``|J − J_fd|`` for an equality task at ``configuration``.

    ``J_fd`` holds the central differences ``(e(q ⊕ δ eᵢ) − e(q ⊖ δ eᵢ)) / 2δ``
    of the task's error along each tangent direction (``⊕``: the configuration's
    own ``integrate``, so free-flyers and other Lie-group joints are stepped in
    their tangent space). An error of order ``δ²`` times the error's curvature is
    expected (about 1e-9 for δ = 1e-6); a wrong Jacobian shows as an entry of
    order one. ``configuration`` is not changed.
    """
    cfg = as_configuration(configuration)
    _, jacobian = task.compute_error_and_jacobian(cfg)  # what the formulations use
    jacobian = np.asarray(jacobian, dtype=float)

    def moved(step: np.ndarray) -> AnyConfiguration:
        q = cfg.integrate(step, 1.0)
        if isinstance(cfg, Configuration):
            return Configuration(cfg.robot, q)
        return JointSpaceConfiguration(q)

    fd = np.zeros_like(jacobian)
    for i in range(cfg.nv):
        step = np.zeros(cfg.nv)
        step[i] = delta
        plus = np.asarray(task.compute_error(moved(step)), dtype=float)
        minus = np.asarray(task.compute_error(moved(-step)), dtype=float)
        fd[:, i] = (plus - minus) / (2.0 * delta)
    return float(np.max(np.abs(jacobian - fd), initial=0.0))


@dataclass
class SnsCheck:
    """Saturation in the Null Space against its references, level by level.

    Attributes:
        v: SNS's velocity (nv; rad/s or m/s).
        qp_v: The lexicographic QP's velocity on the same problem.
        labels: One per level (``"constraints"`` first when constraints gave rows).
        residuals: SNS's level residuals ``‖diag(c)(A v − b)‖`` (units of the rows).
        qp_residuals: The QP's, same levels.
        scales: SNS's task scale per level (1: the whole level was done).
        saturated: Joint names SNS held at a bound, per level.
        limit_violation: Largest amount SNS's velocity leaves the box by (0 if inside).
        closed_form_difference: ``max |v − v_closed_form|`` when no bound is active
            at SNS's answer and every scale is 1 (None otherwise: the two need not agree).
        first_difference: ``(level index, SNS residual − QP residual)`` of the first
            level where they differ by more than the tolerance, or None if none does.
        tolerance: Residuals within this are the same (units of the rows).
    """

    v: np.ndarray
    qp_v: np.ndarray
    labels: list[str]
    residuals: list[float]
    qp_residuals: list[float]
    scales: list[float]
    saturated: list[list[str]]
    limit_violation: float
    closed_form_difference: float | None
    first_difference: tuple[int, float] | None
    tolerance: float

    @property
    def consistent(self) -> bool:
        """Limits held, closed form met where it applies, and SNS never lexicographically better."""
        ok = self.limit_violation <= self.tolerance
        if self.closed_form_difference is not None:
            ok = ok and self.closed_form_difference <= self.tolerance
        if self.first_difference is not None:
            ok = ok and self.first_difference[1] > 0.0
        return ok

    def __str__(self) -> str:
        held = "held" if self.limit_violation <= self.tolerance else "BROKEN"
        lines = [
            f"sns vs lexicographic QP: limits {held} (worst {self.limit_violation:.2e}), "
            + (
                "no level differs"
                if self.first_difference is None
                else f"first differs at {self.labels[self.first_difference[0]]} by "
                f"{self.first_difference[1]:+.3e}"
            )
        ]
        if self.closed_form_difference is not None:
            gap = self.closed_form_difference
            lines.append(f"  nothing binds: max |v - closed form| = {gap:.2e}")
        for k, label in enumerate(self.labels):
            sat = ", ".join(self.saturated[k]) if self.saturated[k] else "none"
            lines.append(
                f"  {label}: residual sns {self.residuals[k]:.4g}, qp {self.qp_residuals[k]:.4g}, "
                f"scale {self.scales[k]:.4g}, saturated: {sat}"
            )
        return "\n".join(lines)


def sns_check(
    stack: Stack | Sequence,
    configuration: AnyConfiguration | Any,
    dt: float,
    limits: Sequence[Any] | Any = None,
    constraints: Sequence[Any] | Any = None,
    eps: float = DEFAULT_EPS,
    solver: str | None = None,
    tolerance: float = 1e-7,
    optimal: bool = True,
) -> SnsCheck:
    """Solve with ``method="sns"`` and the lexicographic QP, and compare them (no assertion).

    Args:
        solver: The QP backend of the lexicographic reference (None: the default).
        tolerance: Residuals, box sides and velocities within this are the same.
        optimal: SNS's ``optimal`` option.
    """
    from .solver import Solver

    stack = as_stack(stack)
    cfg = as_configuration(configuration)
    limits, constraints = as_list(limits), as_list(constraints)
    # project_constraints=False: SNS, the QP and the closed form are compared as
    # velocity-level laws (the position-level correction would move all three).
    sns = Solver(
        stack,
        method="sns",
        limits=limits,
        constraints=constraints,
        eps=eps,
        optimal=optimal,
        project_constraints=False,
    )
    v = sns.solve(cfg, dt)
    res = sns.last_result
    qp = Solver(
        stack,
        solver=solver,
        limits=limits,
        constraints=constraints,
        eps=eps,
        project_constraints=False,
    )
    qp_v = qp.solve(cfg, dt)
    layout = sns.layout
    # The same rows for both answers: each level's weighted rows (the hard level first).
    blocks: list[tuple[np.ndarray, np.ndarray]] = []
    if layout.E.shape[0]:
        blocks.append((layout.E, layout.d))
    blocks += [layout.level(k).weighted for k in range(layout.levels)]
    residuals = [float(np.linalg.norm(A @ v - b)) for A, b in blocks]
    qp_residuals = [float(np.linalg.norm(A @ qp_v - b)) for A, b in blocks]
    lb, ub = layout.lb, layout.ub
    worst = float(max(np.max(lb - v, initial=0.0), np.max(v - ub, initial=0.0)))
    first = None
    for k, (mine, theirs) in enumerate(zip(residuals, qp_residuals, strict=True)):
        if abs(mine - theirs) > tolerance * (1.0 + theirs):
            first = (k, mine - theirs)
            break
    scales = [float(r.scale) for r in res.levels]
    near = tolerance * (1.0 + np.abs(np.where(np.isfinite(lb), lb, 0.0)))
    touches = bool(np.any(v <= lb + near) or np.any(v >= ub - near))
    closed = None
    if not touches and all(s == 1.0 for s in scales):
        levels = ([list(constraints)] if constraints else []) + [list(lv.tasks) for lv in stack]
        closed_v = solve_nullspace(Stack(levels), cfg, dt, eps=eps)
        closed = float(np.max(np.abs(v - closed_v), initial=0.0))
    return SnsCheck(
        v,
        qp_v,
        [r.label for r in res.levels],
        residuals,
        qp_residuals,
        scales,
        [list(r.saturated) for r in res.levels],
        worst,
        closed,
        first,
        tolerance,
    )


def assert_sns_consistent(
    stack: Stack | Sequence,
    configuration: AnyConfiguration | Any,
    dt: float,
    **options: Any,
) -> SnsCheck:
    """Assert Saturation in the Null Space keeps the limits and its references.

    Three checks, on one step (``options`` are those of :func:`sns_check`:
    limits, constraints, eps, solver, tolerance, optimal):

    * the velocity keeps the limits' box;
    * where no bound is active and every level was done whole (scale 1), it is
      the closed-form recursion (hard equality constraints as its first level);
    * at the first level where SNS's residual and the lexicographic QP's
      differ, SNS's is the larger: SNS keeps each task's direction and scales
      it, the QP finds the best compromise within the box, so SNS is never
      better in the lexicographic order.

    Raises:
        AssertionError: with the per-level residuals, scales and saturated joints.
    """
    report = sns_check(stack, configuration, dt, **options)
    if not report.consistent:
        raise AssertionError(f"SNS is not consistent with its references:\n{report}")
    return report
