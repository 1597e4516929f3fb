"""The one list of selectable QP backends: register one, look one up, list them.

:func:`taskqp.backends.factory.get_backend` makes one by name.

A backend module ends with one call::

    register_backend("mysolver", MySolverBackend, exact=True, module="mysolver")

and from then on ``tq.Solver(stack, solver="mysolver")``, :func:`get_backend`,
:func:`available_solvers`, ``taskqp solvers`` on the command line and, for an
exact backend, the lexicographic cascade's fallback (:func:`fallback_backends`)
all know it. Every public module of :mod:`taskqp.backends` is imported with the
package, so a backend added there registers itself; a backend from another
package registers when that package is imported.

Besides the registered backends, every solver qpsolvers finds installed is
selectable as ``"qpsolvers:<name>"`` and, when no registered backend has
that name, as the plain name (``"quadprog"``, ``"clarabel"``...).

Order: :func:`available_solvers` lists the registered backends by
``preference`` (lower first; ties in registration order), then the solvers
reached through qpsolvers. The built-in preferences are kernel 10, daqp 20,
proxqp 30, osqp 40; qpsolvers' active-set solvers count as
:data:`QPSOLVERS_PREFERENCE` (50) among the exact ones; a backend registered
without one gets 100.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from ..exceptions import BackendDefinitionError, UnknownSolverError
from .backend import Backend

#: Backend used when ``solver=None`` (for the Python formulations).
DEFAULT_BACKEND = "daqp"

#: Where qpsolvers' active-set solvers (quadprog...) stand among the exact backends.
QPSOLVERS_PREFERENCE = 50
#: Preference of a backend registered without one: after the built-in ones.
DEFAULT_PREFERENCE = 100


@dataclass(frozen=True)
class BackendEntry:
    """One registered backend (see :func:`register_backend` for the fields)."""

    name: str
    factory: Callable[..., Backend]
    exact: bool
    module: str | None
    available: Callable[[], bool] | None
    aliases: tuple[str, ...]
    preference: int
    note: str

    def installed(self) -> bool:
        """Whether the backend can be made here (its module imports, its check passes)."""
        if self.available is not None:
            return bool(self.available())
        if self.module is None:
            return True
        from importlib.util import find_spec

        return find_spec(self.module) is not None


_ENTRIES: dict[str, BackendEntry] = {}
_ALIASES: dict[str, str] = {}


def register_backend(
    name: str,
    factory: Callable[..., Backend],
    *,
    exact: bool,
    module: str | None = None,
    available: Callable[[], bool] | None = None,
    aliases: Sequence[str] = (),
    preference: int = DEFAULT_PREFERENCE,
    note: str = "",
) -> BackendEntry:
    """Make ``factory(**settings)`` selectable as ``solver=name`` everywhere.

    Args:
        name: The name users pass (case-insensitive; no ``"qpsolvers:"`` prefix).
        factory: Called with the user's settings, returns a
            :class:`~taskqp.backends.backend.Backend`; usually the class itself.
        exact: True for an active-set solver (answers exact to rounding): it
            then joins :func:`fallback_backends`, which the lexicographic
            cascade tries when the chosen backend fails on a feasible level.
            Must match the backend's own ``exact`` attribute.
        module: Top-level module the backend needs (``"daqp"``); the backend
            counts as installed when it can be found. None: always installed.
        available: Instead of ``module``, a function that says whether the
            backend can be made here.
        aliases: Other names for the same backend.
        preference: Order among the backends (lower first) in listings and
            among the exact fallbacks; see the module docstring.
        note: One line for ``taskqp solvers``.

    Returns:
        The entry, as :func:`backend_entry` returns it.

    Raises:
        BackendDefinitionError: the name or an alias is taken, or is not a
            plain name, or ``factory`` is not callable.
    """
    key = _checked_name(name)
    if not callable(factory):
        raise BackendDefinitionError(
            f"register_backend({name!r}): factory must be callable (a Backend subclass or a "
            f"function returning a Backend), got {type(factory).__name__}"
        )
    keys = [key, *(_checked_name(a) for a in aliases)]
    for k in keys:
        if k in _ENTRIES or k in _ALIASES:
            raise BackendDefinitionError(
                f"register_backend({name!r}): the name {k!r} is already registered; "
                "call unregister_backend first to replace it"
            )
    entry = BackendEntry(
        key, factory, bool(exact), module, available, tuple(keys[1:]), int(preference), note
    )
    _ENTRIES[key] = entry
    for alias in entry.aliases:
        _ALIASES[alias] = key
    return entry


def unregister_backend(name: str) -> None:
    """Remove a registered backend and its aliases (raises UnknownSolverError if absent)."""
    key = _ALIASES.get(name.lower(), name.lower())
    entry = _ENTRIES.pop(key, None)
    if entry is None:
        raise UnknownSolverError(f"no backend {name!r} is registered")
    for alias in entry.aliases:
        _ALIASES.pop(alias, None)


def _checked_name(name: str) -> str:
    if not isinstance(name, str) or not name or ":" in name or name != name.strip():
        raise BackendDefinitionError(
            f"a backend name must be a non-empty string without ':' or spaces, got {name!r}"
        )
    return name.lower()


def backend_entry(name: str) -> BackendEntry | None:
    """The registered entry called ``name`` (or one of its aliases), or None."""
    key = name.lower()
    return _ENTRIES.get(_ALIASES.get(key, key))


def registered_backends(installed: bool = True) -> list[BackendEntry]:
    """Registered backends in preference order (only those installed here, by default)."""
    ordered = sorted(_ENTRIES.values(), key=lambda e: e.preference)  # stable: ties keep order
    return [e for e in ordered if not installed or e.installed()]


def registered_names() -> frozenset[str]:
    """Every registered name and alias (installed or not)."""
    return frozenset(_ENTRIES) | frozenset(_ALIASES)


def wrapped_solvers() -> tuple[list[str], frozenset[str]]:
    """Solvers qpsolvers finds installed, and which of them are active-set (exact)."""
    from .qpsolvers import EXACT_SOLVERS, installed

    return installed(), EXACT_SOLVERS


def available_solvers(exact: bool | None = None) -> list[str]:
    """Names :func:`get_backend` accepts here (installed solvers only).

    Registered backends first (by preference), then qpsolvers' solvers that no
    registered backend shadows, by their plain name, then every qpsolvers
    solver as ``"qpsolvers:<name>"``.

    Args:
        exact: True: only exact (active-set) backends; False: only first-order
            ones; None (default): all.
    """
    entries = registered_backends()
    wrapped, exact_wrapped = wrapped_solvers()
    if exact is not None:
        entries = [e for e in entries if e.exact == exact]
        wrapped = [s for s in wrapped if (s in exact_wrapped) == exact]
    shadowed = registered_names()
    plain = [s for s in wrapped if s not in shadowed]
    return [e.name for e in entries] + plain + [f"qpsolvers:{s}" for s in wrapped]


def fallback_backends(exclude: str | None = None) -> list[str]:
    """Exact backends installed here, in the order the cascade tries them when one fails.

    Registered exact backends and qpsolvers' active-set solvers (by their plain
    name, at :data:`QPSOLVERS_PREFERENCE`), sorted by preference; ``exclude``
    (a backend's name, plain or ``"qpsolvers:"``) is left out.
    """
    ranked = [(e.preference, e.name) for e in registered_backends() if e.exact]
    wrapped, exact_wrapped = wrapped_solvers()
    shadowed = registered_names()
    ranked += [
        (QPSOLVERS_PREFERENCE, s) for s in wrapped if s in exact_wrapped and s not in shadowed
    ]
    ranked.sort(key=lambda r: r[0])
    skip = None if exclude is None else exclude.lower().removeprefix("qpsolvers:")
    return [name for _, name in ranked if name != skip]


def is_backend_name(name: str) -> bool:
    """Whether ``name`` names a backend: registered (installed or not), an alias, or qpsolvers'."""
    key = name.lower()
    return key in registered_names() or key.startswith("qpsolvers:") or key in wrapped_solvers()[0]
