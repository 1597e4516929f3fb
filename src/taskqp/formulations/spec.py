"""What a formulation is given: the problem and its settings, as one immutable value."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Any

from ..linalg import DEFAULT_EPS
from ..stack import Stack


def _frozen(mapping: Mapping[str, Any] | None = None) -> Mapping[str, Any]:
    return MappingProxyType(dict(mapping or {}))


@dataclass(frozen=True)
class FormulationSpec:
    """A stack, its hard part and the settings a formulation reads, fixed at construction.

    :class:`~taskqp.Solver` checks its arguments and builds one; a formulation
    keeps it as ``spec`` and never reads the Solver back.

    Attributes:
        stack: The priority levels.
        limits: Hard limits (combined into one velocity box each step).
        constraints: Tasks held as hard equalities / inequalities.
        eps: Singular-value truncation threshold (dimensionless, on σ).
        damping: λ of the damped inverse (closed form, cascade) or of the
            ``½ λ‖v‖²`` regulariser (weighted); None for the formulation's default.
        solver_name: The backend asked for (a name, a backend, or None: the default).
        backend_options: Settings handed to that backend by name.
        options: The formulation's own options (``fast_path``, ``on_infeasible``...).
    """

    stack: Stack
    limits: tuple[Any, ...] = ()
    constraints: tuple[Any, ...] = ()
    eps: float = DEFAULT_EPS
    damping: float | None = None
    solver_name: Any = None
    backend_options: Mapping[str, Any] = field(default_factory=_frozen)
    options: Mapping[str, Any] = field(default_factory=_frozen)

    def __post_init__(self) -> None:
        # Tuples and read-only mappings: a spec cannot be changed through what it holds.
        object.__setattr__(self, "limits", tuple(self.limits))
        object.__setattr__(self, "constraints", tuple(self.constraints))
        object.__setattr__(self, "backend_options", _frozen(self.backend_options))
        object.__setattr__(self, "options", _frozen(self.options))

    def on_backend(self, solver_name: Any) -> FormulationSpec:
        """The same problem and options on another backend (with no backend settings)."""
        return replace(self, solver_name=solver_name, backend_options={})
