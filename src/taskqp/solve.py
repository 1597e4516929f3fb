"""The front door: ``tq.solve`` and the stateful ``tq.Solver``."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from . import kernel
from ._validation import all_finite, check_dt
from .configuration import AnyConfiguration, as_configuration
from .exceptions import InvalidInputError, NonFiniteError, UnknownMethodError, UnsupportedError
from .linalg import DEFAULT_EPS
from .stack import Stack, as_stack

#: Formulation names accepted by ``method=``.
METHODS = ("lexicographic", "weighted", "nullspace", "nullspace_successive")


def _check_method(method: str) -> str:
    if method not in METHODS:
        raise UnknownMethodError(
            f"unknown method {method!r}; choose one of {', '.join(repr(m) for m in METHODS)}"
        )
    return method


def _check_nonnegative_scalar(value: Any, name: str) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{name} must be a number, got {value!r}") from exc
    if not np.isfinite(x) or x < 0.0:
        raise InvalidInputError(f"{name} must be finite and >= 0, got {value!r}")
    return x


class Solver:
    """A stack, a formulation and a backend, kept across control steps.

    Keeps the backend's workspace and warm start between calls to :meth:`solve`.

    Args:
        stack: The task stack (levels first-to-last in priority).
        method: ``"lexicographic"`` (strict priorities, QP), ``"weighted"``
            (one QP), ``"nullspace"`` (closed form, reference) or
            ``"nullspace_successive"`` (the successive-projection formula).
        solver: None (default) or ``"kernel"``: the compiled kernel runs the whole
            cascade / weighted QP. Any backend name (see
            :func:`taskqp.available_solvers`) runs the Python formulation with that
            backend's level QPs.
        limits: Hard limits (``ConfigurationLimit``, ``VelocityLimit``...).
        constraints: Tasks held as hard equalities/inequalities.
        eps: Singular-value truncation threshold of the closed form and of
            the lexicographic null-space bases.
        damping: Closed form and lexicographic QP: the damped inverse's λ (each level
            inverts σ as σ/(σ² + λ²)). Weighted QP: the ``½ λ‖v‖²`` regulariser.
        backend_options: Settings passed to the backend by name, e.g.
            ``{"max_iter": 200}`` for osqp, ``{"eps_abs": 1e-8}`` for proxqp.
        **options: Formulation options (``fast_path``, ``on_infeasible``,
            ``native_hierarchy``...; see the formulation classes).
    """

    def __init__(
        self,
        stack: Stack | Sequence,
        method: str = "lexicographic",
        solver: str | None = None,
        limits: Sequence[Any] | None = None,
        constraints: Sequence[Any] | None = None,
        eps: float = DEFAULT_EPS,
        damping: float | None = None,
        backend_options: dict[str, Any] | None = None,
        **options: Any,
    ) -> None:
        self.stack = as_stack(stack)
        self.backend_options = dict(backend_options or {})
        self.method = _check_method(method)
        self.solver_name = solver
        self.limits = list(limits or [])
        #: Limits that need the last velocity (AccelerationLimit), asked once.
        self._remember = [
            f for f in (getattr(lim, "set_previous_velocity", None) for lim in self.limits) if f
        ]
        self.constraints = list(constraints or [])
        self.eps = _check_nonnegative_scalar(eps, "eps (singular-value threshold)")
        self.damping = None if damping is None else _check_nonnegative_scalar(damping, "damping")
        self.options = options
        self._impl: Any = None
        self.last_velocity: np.ndarray | None = None
        self.last_result: Any = None
        if self.method.startswith("nullspace"):
            if self.limits or self.constraints:
                raise UnsupportedError(
                    f"method={self.method!r} (closed form) cannot honour limits or hard "
                    "constraints; use method='lexicographic' or 'weighted', or drop them"
                )
        else:
            self._impl = self._make_qp()

    def _make_qp(self) -> Any:
        import inspect

        compiled = self._uses_kernel()
        if self.method == "weighted":
            if compiled:
                from .formulations.compiled import CompiledWeighted as Formulation
            else:
                from .formulations.weighted import WeightedQP as Formulation
        elif compiled:
            from .formulations.compiled import CompiledLexicographic as Formulation
        else:
            from .formulations.lexicographic import LexicographicQP as Formulation
        accepted = [p for p in inspect.signature(Formulation).parameters if p != "owner"]
        unknown = sorted(set(self.options) - set(accepted))
        if unknown:
            # A bare TypeError would not say which options exist; backend settings go
            # through a ready backend: solver=taskqp.backends.get_backend(name, **settings).
            raise UnsupportedError(
                f"method {self.method!r} does not take option(s) {', '.join(unknown)}; "
                f"it takes: {', '.join(accepted)}. For backend settings pass "
                "backend_options={'max_iter': ...}"
            )
        return Formulation(self, **self.options)

    def _uses_kernel(self) -> bool:
        """``solver=None`` (the default) and ``solver="kernel"`` run the compiled kernel.

        Without a built kernel the default falls back to the Python cascade on
        DAQP (with a warning); asking for ``"kernel"`` by name then raises.
        """
        name = self.solver_name
        asked = isinstance(name, str) and name.lower() == kernel.NAME
        if not (asked or name is None):
            return False
        if asked:
            if self.backend_options:
                raise UnsupportedError(
                    "solver='kernel' takes no backend_options; its settings are the "
                    "formulation's options (fast_path, regularization, ...)"
                )
            kernel.module()  # a clear error when it was not built
            return True
        if self.options.get("native_hierarchy") or self.backend_options:
            return False  # DAQP's own hierarchy, or settings meant for the default backend
        if not kernel.available():
            kernel.warn_missing()
            return False
        return True

    @property
    def layout(self) -> Any:
        """The compiled :class:`~taskqp.problem.ProblemLayout` (None before the first solve,
        and for the Python formulations, which gather their rows afresh each step).

        ``solver.layout.level(k)`` shows level k's rows at the last configuration solved.
        """
        return getattr(self._impl, "layout", None)

    def solve(self, configuration: AnyConfiguration | Any, dt: float) -> np.ndarray:
        """Joint velocity (nv, rad/s or m/s) that realises the stack at ``configuration``.

        Args:
            configuration: Current :class:`~taskqp.Configuration`, or a plain
                joint vector ``q`` for stacks that need no robot model.
            dt: Control period (s); task rows ask for ``gain · error / dt``.
        """
        dt = check_dt(dt)
        cfg = as_configuration(configuration)
        if self.method.startswith("nullspace"):
            from .formulations.nullspace import solve_nullspace

            variant = "successive" if self.method == "nullspace_successive" else "recursive"
            v = solve_nullspace(
                self.stack, cfg, dt, eps=self.eps, damping=self.damping or 0.0, variant=variant
            )
        else:
            v = self._impl.solve(cfg, dt)
            self.last_result = getattr(self._impl, "last_result", None)
        if not all_finite(v):
            raise NonFiniteError(
                f"method {self.method!r} produced a non-finite velocity; this is a bug, "
                "please report it with the stack and configuration"
            )
        self.last_velocity = v
        for remember in self._remember:
            remember(v)
        return v

    def reset(self) -> None:
        """Forget warm starts and remembered velocities (e.g. after a pause)."""
        self.last_velocity = None
        backend = getattr(self._impl, "backend", None)
        if backend is not None:
            backend.reset()
        for limit in self.limits:
            forget = getattr(limit, "reset", None)  # AccelerationLimit: start again from rest
            if forget is not None:
                forget()


def solve(
    stack: Stack | Sequence,
    configuration: AnyConfiguration | Any,
    dt: float,
    method: str = "lexicographic",
    solver: str | None = None,
    limits: Sequence[Any] | None = None,
    constraints: Sequence[Any] | None = None,
    eps: float = DEFAULT_EPS,
    damping: float | None = None,
    backend_options: dict[str, Any] | None = None,
    **options: Any,
) -> np.ndarray:
    """One-shot solve; see :class:`Solver` for the arguments.

    ``dt`` is the control period (s). Returns the joint velocity ``v`` (nv;
    rad/s or m/s, a floating base's first six entries its twist in its own axes).
    """
    return Solver(
        stack,
        method=method,
        solver=solver,
        limits=limits,
        constraints=constraints,
        eps=eps,
        damping=damping,
        backend_options=backend_options,
        **options,
    ).solve(configuration, dt)
