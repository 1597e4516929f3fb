"""The contenders: one runner per library, method and solver, stepping a problem.

placo's and mink's runners (``compare_placo.py``, ``compare_mink.py``) derive
from :class:`Runner` too: they keep their own joint layout and convert, untimed,
through :meth:`Runner.q` and :meth:`Runner.pin_velocity`.
"""

from __future__ import annotations

import numpy as np
from problems import Built, Problem, build_pink, build_taskqp, taskqp_stack

import taskqp as tq

PINK_SOLVERS_PREFERRED = ("daqp", "quadprog", "proxqp", "osqp")


class Runner:
    """One library + method + solver on one problem. Subclasses fill ``reset`` and ``solve``."""

    label: str = ""
    family: str = ""  # "pink", "taskqp", "numpy", "placo", "mink"
    method: str = ""
    solver: str = ""

    def __init__(self, problem: Problem) -> None:
        self.problem = problem
        self.built: Built | None = None

    def reset(self) -> None:
        """Back to q0 with the targets of t = 0 and a fresh solver (no warm start)."""
        raise NotImplementedError

    def solve(self) -> np.ndarray:
        """Velocity at the current configuration (nv)."""
        raise NotImplementedError

    def integrate(self, v: np.ndarray) -> None:
        self.built.configuration.integrate_inplace(v, self.problem.dt)

    def set_time(self, t: float) -> None:
        self.built.set_time(t)

    @property
    def q(self) -> np.ndarray:
        """Configuration in the Pinocchio layout of :func:`problems.load_robot` (untimed)."""
        return np.array(self.built.configuration.q)

    def pin_velocity(self, v: np.ndarray, q: np.ndarray | None = None) -> np.ndarray:
        """``v`` as returned by :meth:`solve`, in the Pinocchio layout (untimed, for checks).

        ``q``: the configuration (Pinocchio layout) ``v`` was computed at, for
        layouts whose conversion depends on it; default: the current one.
        """
        return v

    def tracking_target(self) -> object:
        """Current target of the moving task (``pin.SE3`` or CoM position)."""
        return _current_target(self)


class PinkRunner(Runner):
    family = "pink"
    method = "weighted"

    def __init__(self, problem: Problem, solver: str) -> None:
        super().__init__(problem)
        self.solver = solver
        self.label = f"pink {solver}"

    def reset(self) -> None:
        self.built = build_pink(self.problem)
        self._tasks = list(self.built.tasks.values())

    def solve(self) -> np.ndarray:
        from pink import solve_ik

        return solve_ik(
            self.built.configuration,
            self._tasks,
            self.problem.dt,
            solver=self.solver,
            damping=self.problem.damping,
            limits=self.built.limits,
            safety_break=False,
        )


class TaskqpRunner(Runner):
    family = "taskqp"

    def __init__(self, problem: Problem, method: str, solver: str | None = None) -> None:
        super().__init__(problem)
        self.method = method
        self.solver = solver or ""
        self.label = f"taskqp {method}" + (f" {solver}" if solver else "")

    def make_solver(self, built: Built) -> tq.Solver:
        stack = taskqp_stack(self.problem, built)
        if self.method.startswith("nullspace"):
            return tq.Solver(stack, method=self.method)
        kwargs = {}
        if self.method == "weighted":
            kwargs["damping"] = self.problem.damping
        return tq.Solver(
            stack, method=self.method, solver=self.solver or None, limits=built.limits, **kwargs
        )

    def reset(self) -> None:
        self.built = build_taskqp(self.problem)
        self.engine = self.make_solver(self.built)

    def solve(self) -> np.ndarray:
        return self.engine.solve(self.built.configuration, self.problem.dt)


class NumpyPinvRunner(Runner):
    """The bare-numpy baseline of the closed form: the same rows, ``np.linalg.pinv`` per level.

    What a user would write by hand: stack each level's weighted rows, one
    ``pinv`` per level reused for the increment and the projector.
    """

    family = "numpy"
    method = "nullspace"
    solver = "np.linalg.pinv"
    label = "numpy pinv"
    rcond = 1e-6  # relative cut-off; the problems' singular values are far from it

    def reset(self) -> None:
        self.built = build_taskqp(self.problem)
        self._levels = [[self.built.tasks[s.name] for s in lv] for lv in self.problem.levels]

    def solve(self) -> np.ndarray:
        cfg, dt = self.built.configuration, self.problem.dt
        nv = cfg.nv
        v = np.zeros(nv)
        N = np.eye(nv)
        for level in self._levels:
            rows = [t.compute_rows(cfg, dt) for t in level]
            A = np.vstack([r.A * r.cost[:, None] for r in rows])
            b = np.concatenate([r.b * r.cost for r in rows])
            M = A @ N
            P = np.linalg.pinv(M, rcond=self.rcond)
            v = v + P @ (b - A @ v)
            N = N - P @ M
        return v


def _current_target(runner: Runner) -> object:
    task = runner.built.tasks[runner.problem.moving]
    for attr in ("target", "transform_target_to_world", "target_com"):
        value = getattr(task, attr, None)
        if value is not None:
            return value
    raise AttributeError(f"no target on {task!r}")


def import_everything() -> None:
    """Import taskqp's formulations, backends and limits (they are otherwise imported lazily)."""
    import importlib
    import pkgutil

    for package in ("taskqp.formulations", "taskqp.backends", "taskqp.limits"):
        module = importlib.import_module(package)
        for info in pkgutil.iter_modules(module.__path__):
            importlib.import_module(f"{package}.{info.name}")


def pink_solvers() -> list[str]:
    import qpsolvers

    return [s for s in PINK_SOLVERS_PREFERRED if s in qpsolvers.available_solvers]


#: taskqp backends benchmarked, in this order (native ones, then quadprog through qpsolvers).
#: taskqp backends timed; "kernel" is the default (solver=None): the compiled kernel.
TASKQP_SOLVERS_PREFERRED = ("kernel", "daqp", "quadprog", "proxqp", "osqp")


def taskqp_solvers() -> list[str]:
    fn = getattr(tq, "available_solvers", None)
    if fn is None:
        from taskqp.backends import available_solvers as fn
    names = set(fn())
    return [s for s in TASKQP_SOLVERS_PREFERRED if s in names]


def taskqp_methods() -> list[str]:
    methods = [m for m in ("weighted", "lexicographic") if m in tq.METHODS]
    try:
        import taskqp.formulations.weighted  # noqa: F401

        has_qp = True
    except ImportError:
        has_qp = False
    return methods if has_qp else []
