"""Make a QP backend by name: a registered one, or a solver reached through qpsolvers.

The names come from :mod:`taskqp.backends.registry`; the messages for a name
that is unknown or not installed say what is (and which pip package brings it).
"""

from __future__ import annotations

from typing import Any

from ..exceptions import BackendDefinitionError, UnknownSolverError
from .backend import Backend
from .hints import PIP_PACKAGES, nearest_names, pip_hint
from .registry import (
    DEFAULT_BACKEND,
    BackendEntry,
    available_solvers,
    backend_entry,
    registered_names,
    wrapped_solvers,
)


def install_hint(name: str) -> str:
    """``"; install it with `pip install clarabel` (or `taskqp[all]`)"``, or ``""``.

    Args:
        name: A backend's name, an alias or ``"qpsolvers:<solver>"``.
    """
    key = name.lower()
    entry = backend_entry(key)
    return pip_hint((entry.name if entry is not None else key).removeprefix("qpsolvers:"))


def get_backend(name: str | Backend | None = None, **options: Any) -> Backend:
    """The backend called ``name`` (None: :data:`DEFAULT_BACKEND`).

    Args:
        name: A name :func:`available_solvers` lists, an alias, or a ready
            :class:`~taskqp.backends.backend.Backend` (returned as is).
        **options: Backend settings (e.g. ``max_iter=...``, ``eps_abs=...``).

    Raises:
        UnknownSolverError: unknown or not installed; the message lists what is.
    """
    if isinstance(name, Backend):
        if options:
            raise UnknownSolverError("options cannot be applied to a ready Backend instance")
        return name
    if name is None:
        name = DEFAULT_BACKEND
    if not isinstance(name, str):
        raise UnknownSolverError(f"solver must be a name or a Backend, got {type(name).__name__}")
    from .qpsolvers import QpsolversBackend

    key = name.lower()
    if key.startswith("qpsolvers:"):
        return QpsolversBackend(key.split(":", 1)[1], **options)
    entry = backend_entry(key)
    if entry is not None:
        return _make_registered(entry, name, options)
    if key in wrapped_solvers()[0]:
        return QpsolversBackend(key, **options)
    raise UnknownSolverError(
        f"unknown or uninstalled solver {name!r}{did_you_mean(key)}; installed: "
        f"{', '.join(available_solvers())}" + install_hint(name)
    )


def _make_registered(entry: BackendEntry, name: str, options: dict[str, Any]) -> Backend:
    """``entry``'s backend, made with ``options``, once its factory's answer is checked."""
    if not entry.installed():
        need = f"the {entry.module!r} package" if entry.module else "something"
        raise UnknownSolverError(
            f"solver {name!r} needs {need}, which is not installed here; "
            f"installed: {', '.join(available_solvers())}" + install_hint(name)
        )
    backend = entry.factory(**options)
    if not isinstance(backend, Backend) or backend.exact != entry.exact:
        raise BackendDefinitionError(
            f"backend {entry.name!r}: its factory returned "
            + (
                f"a {type(backend).__name__}, not a Backend"
                if not isinstance(backend, Backend)
                else f"a backend with exact={backend.exact}, registered with exact={entry.exact}"
            )
        )
    return backend


def did_you_mean(key: str, qpsolvers_only: bool = False) -> str:
    """``" (did you mean 'daqp'?)"`` for the backend names nearest ``key`` (difflib), or ``""``.

    Every name a user could mean: registered ones (installed or not) and their
    aliases, qpsolvers' installed solvers, and the solvers taskqp knows a pip
    package for (with ``qpsolvers_only``, only the last two).
    """
    names = {*wrapped_solvers()[0], *PIP_PACKAGES}
    if not qpsolvers_only:
        names |= registered_names()
    return nearest_names(key, names)
