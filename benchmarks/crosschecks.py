"""Cross-checks: each contender's velocity against independent references (untimed pass).

They run in a separate pass from the timed runs (:func:`cross_check`), so the
extra solves never disturb the timed runs' caches; :func:`cross_check_other`
compares placo and mink with taskqp weighted.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from problems import Built, Problem, build_pink, load_robot, taskqp_stack
from runners import Runner, TaskqpRunner

import taskqp as tq


@dataclass
class CrossCheck:
    """Agreement of one taskqp contender with independent references (rad/s)."""

    label: str
    reference: str
    checked_steps: int = 0
    inactive_steps: int = 0
    max_diff_inactive: float = 0.0
    max_diff_all: float = 0.0

    def as_dict(self) -> dict:
        return dict(self.__dict__)


class _PinkQP:
    """Pink's QP at an arbitrary q (its own configuration), for references."""

    def __init__(self, problem: Problem) -> None:
        import pink

        self.problem = problem
        self.built = build_pink(problem)
        self.model = self.built.configuration.model
        self.cfg = pink.Configuration(
            self.model, self.model.createData(), load_robot(problem.robot).q0
        )

    def qp(self, q: np.ndarray, targets: dict[str, object]):
        from pink import build_ik

        self.cfg.update(q)
        for name, task in self.built.tasks.items():
            task.set_target(targets[name])
        return build_ik(
            self.cfg,
            list(self.built.tasks.values()),
            self.problem.dt,
            damping=self.problem.damping,
            limits=self.built.limits,
        )

    def closed_form(self, problem_qp) -> np.ndarray:
        """Unconstrained minimiser ``−H⁻¹c / dt`` (the weighted least-squares velocity)."""
        return -np.linalg.solve(problem_qp.P, problem_qp.q) / self.problem.dt

    def solve(self, problem_qp, solver: str) -> np.ndarray | None:
        import qpsolvers

        x = qpsolvers.solve_problem(problem_qp, solver=solver).x
        return None if x is None else x / self.problem.dt

    def inactive(self, problem_qp, v: np.ndarray, tol: float = 1e-10) -> bool:
        """True if the reference ``v`` already satisfies every limit row (tol in Δq units).

        The reference is the unconstrained optimum (weighted least squares, or
        the closed-form recursion level by level); if it is feasible it is also
        the constrained optimum, so the QP's answer must equal it. (A joint
        resting exactly on its limit, like Talos's grippers, keeps a row tight
        at every step; tightness alone does not change the optimum.)
        """
        if problem_qp.G is None:
            return True
        return bool(np.all(problem_qp.G @ (v * self.problem.dt) <= problem_qp.h + tol))


def _targets_of(built: Built) -> dict[str, object]:
    out = {}
    for name, task in built.tasks.items():
        out[name] = task.target.copy() if hasattr(task.target, "copy") else task.target
    return out


def cross_check(
    problem: Problem,
    runner: TaskqpRunner,
    steps: int,
    every: int,
    reference_backend: str | None,
    progress=None,
) -> list[CrossCheck]:
    """Step ``runner`` through the trajectory and compare its ``v`` with references.

    References, all evaluated at the runner's own configuration:
    - weighted: the unconstrained weighted least squares from Pink's Hessian
      (only where no limit is active), and Pink's QP solved by quadprog (always);
    - lexicographic: taskqp's closed-form recursion (``nullspace``, only where no
      limit is active);
    - both: the same method on ``reference_backend`` (always).
    """
    runner.reset()
    pink_qp = _PinkQP(problem)
    closed = tq.Solver(taskqp_stack(problem, runner.built), method="nullspace")
    other = None
    if (
        reference_backend
        and reference_backend != runner.solver
        and runner.method in ("weighted", "lexicographic")
    ):
        other_runner = TaskqpRunner(problem, runner.method, reference_backend)
        other = other_runner.make_solver(runner.built)
    checks = {
        "closed form": CrossCheck(runner.label, "closed form (WLS / recursion)"),
        "pink quadprog": CrossCheck(runner.label, "Pink + quadprog, same QP"),
        "backend": CrossCheck(runner.label, f"taskqp {runner.method} {reference_backend}"),
    }
    dt = problem.dt

    for k in range(steps):
        if progress is not None:
            progress.value = k
        runner.set_time(k * dt)
        try:
            v = runner.solve()
        except Exception:
            continue
        if k % every == 0:
            cfg = runner.built.configuration
            q = cfg.q
            qp = pink_qp.qp(q, _targets_of(runner.built))
            if runner.method == "weighted":
                ref = pink_qp.closed_form(qp)
                _record(
                    checks["closed form"], float(np.max(np.abs(v - ref))), pink_qp.inactive(qp, ref)
                )
                ref_qp = pink_qp.solve(qp, "quadprog")
                if ref_qp is not None:
                    _record(
                        checks["pink quadprog"],
                        float(np.max(np.abs(v - ref_qp))),
                        pink_qp.inactive(qp, ref_qp),
                    )
            else:
                ref = closed.solve(cfg, dt)
                _record(
                    checks["closed form"], float(np.max(np.abs(v - ref))), pink_qp.inactive(qp, ref)
                )
            if other is not None:
                try:
                    ref_b = other.solve(cfg, dt)
                    _record(
                        checks["backend"],
                        float(np.max(np.abs(v - ref_b))),
                        pink_qp.inactive(qp, ref_b),
                    )
                except Exception:
                    pass
        runner.integrate(v)
    return [c for c in checks.values() if c.checked_steps]


def _hard_constraint_solver(
    problem: Problem, built: Built, hard: tuple[str, ...], backend: str | None
) -> tq.Solver:
    """taskqp weighted with the tasks ``hard`` as hard equality constraints."""
    levels = [[built.tasks[s.name] for s in lv if s.name not in hard] for lv in problem.levels]
    levels = [lv for lv in levels if lv]
    return tq.Solver(
        tq.Stack(levels),
        method="weighted",
        solver=backend,
        limits=built.limits,
        constraints=[built.tasks[name] for name in hard],
        damping=problem.damping,
    )


def cross_check_other(
    runner: Runner, steps: int, every: int, backend: str | None, progress=None
) -> list[CrossCheck]:
    """Another library's velocities against taskqp weighted, at that library's own states.

    ``runner`` (placo, mink) steps through its trajectory; every ``every``
    steps, taskqp weighted on ``runner.reference_problem`` (the same problem,
    with the other library's limit gain where it has no choice) solves at the
    same configuration and targets, and the largest ``|Δv|`` (Pinocchio layout,
    free-flyer included) is recorded. ``runner.hard``: tasks the other library
    holds as hard constraints, held so by taskqp too. 'free' steps are those
    where the unconstrained weighted least squares (Pink's Hessian, soft tasks
    only) already satisfies every limit.
    """
    problem = runner.reference_problem
    hard = tuple(getattr(runner, "hard", ()))
    runner.reset()
    ref = TaskqpRunner(problem, "weighted", backend)
    ref.reset()
    if hard:
        ref.engine = _hard_constraint_solver(problem, ref.built, hard, backend)
    try:
        pink_qp = _PinkQP(problem)  # limit rows, and the least squares for 'free' steps
    except ImportError:
        pink_qp = None
    own = getattr(runner, "formulation_velocity", None)
    own_check = CrossCheck(runner.label, getattr(runner, "formulation_note", "own QP rebuilt"))
    note = getattr(runner, "reference_note", "")
    reference = f"taskqp weighted {backend or ''}".rstrip()
    if hard:
        reference += f", {'+'.join(hard)} hard"
    if note:
        reference += f" ({note})"
    check = CrossCheck(runner.label, reference)
    dt = problem.dt
    for k in range(steps):
        if progress is not None:
            progress.value = k
        runner.set_time(k * dt)
        q = runner.q
        try:
            v = runner.solve()
        except Exception:
            continue
        if k % every == 0:
            ref.set_time(k * dt)
            ref.built.configuration.update(q)
            try:
                v_ref = ref.solve()
            except Exception:
                v_ref = None
            v_pin = runner.pin_velocity(v, q)
            inactive = False
            qp = None
            if pink_qp is not None:
                qp = pink_qp.qp(q, _targets_of(ref.built))
                # With hard tasks the soft least squares is no reference: no 'free' steps.
                inactive = not hard and pink_qp.inactive(qp, pink_qp.closed_form(qp))
            if v_ref is not None:
                _record(check, float(np.max(np.abs(v_pin - v_ref))), inactive)
            if own is not None and qp is not None:
                v_own = own(q, _targets_of(ref.built), qp.G, qp.h)
                if v_own is not None:
                    _record(own_check, float(np.max(np.abs(v_pin - v_own))), inactive)
        runner.integrate(v)
    return [c for c in (check, own_check) if c.checked_steps]


def _record(check: CrossCheck, diff: float, inactive: bool) -> None:
    check.checked_steps += 1
    check.max_diff_all = max(check.max_diff_all, diff)
    if inactive:
        check.inactive_steps += 1
        check.max_diff_inactive = max(check.max_diff_inactive, diff)


# ------------------------------------------------------------------ solvers
