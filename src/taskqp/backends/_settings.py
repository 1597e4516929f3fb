"""Backend settings checked by name and type when a backend is made.

A QP solver told ``max_iter=200`` under a name it does not know either keeps
the entry and never reads it (DAQP) or fails at its first solve (OSQP), far
from the call that made the mistake. Each native backend therefore lists the
settings its solver reads, with their kinds, taken from the solver's own
defaults where it exposes them, and :func:`check_settings` refuses anything
else at construction with a :class:`~taskqp.exceptions.BackendSettingError`
naming the backend, the setting and the accepted names.
"""

from __future__ import annotations

import difflib
import functools
import numbers
from collections.abc import Mapping
from typing import Any

from ..exceptions import BackendSettingError

#: Kinds a setting may have: a count, a real number, a flag, or anything (enums, arrays...).
INTEGER, REAL, FLAG, ANY = "an integer", "a real number", "True or False", "any value"


def kind_of(default: Any) -> str:
    """The kind of a setting from its default value."""
    if isinstance(default, bool):
        return FLAG
    if isinstance(default, numbers.Integral):
        return INTEGER
    if isinstance(default, numbers.Real):
        return REAL
    return ANY


def _fits(value: Any, kind: str) -> bool:
    if kind == ANY:
        return True
    if kind == FLAG:
        return isinstance(value, (bool, numbers.Integral)) and value in (0, 1)
    if kind == INTEGER:  # True/False pass: C solvers keep their flags as ints
        return isinstance(value, numbers.Integral)
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _shown(value: Any) -> str:
    """``repr`` of a value, numpy scalars as the Python number they hold (1e4 stays 10000.0)."""
    item = getattr(value, "item", None)
    return repr(item() if callable(item) and getattr(value, "ndim", None) == 0 else value)


def check_settings(
    backend: str,
    given: Mapping[str, Any],
    accepted: Mapping[str, str],
    renamed: Mapping[str, str] | None = None,
) -> None:
    """Refuse settings ``backend`` does not take, or of the wrong kind.

    Args:
        backend: Name for the message (``"daqp"``, ``"qpsolvers:osqp"``...).
        given: The settings passed, by name.
        accepted: Setting name -> kind (:data:`INTEGER`, :data:`REAL`, :data:`FLAG`, :data:`ANY`).
        renamed: Names other solvers use -> this backend's name for the same
            thing (e.g. ``max_iter`` -> ``iter_limit`` for DAQP), for the hint.

    Raises:
        BackendSettingError: an unknown name (with the nearest accepted names) or
            a value of the wrong kind.
    """
    renamed = renamed or {}
    for name, value in given.items():
        if name not in accepted:
            if name in renamed:
                hint = f"{backend} calls it {renamed[name]!r}"
            else:
                near = difflib.get_close_matches(str(name), list(accepted), n=3, cutoff=0.6)
                hint = "did you mean " + " or ".join(repr(n) for n in near) + "?" if near else ""
            raise BackendSettingError(
                f"backend {backend!r} has no setting {name!r}"
                + (f"; {hint}" if hint else "")
                + f". Its settings: {', '.join(sorted(accepted)) or 'none'}"
            )
        kind = accepted[name]
        if not _fits(value, kind):
            raise BackendSettingError(
                f"backend {backend!r}: setting {name!r} must be {kind}, got {_shown(value)}"
            )


@functools.cache
def daqp_settings() -> dict[str, str]:
    """DAQP's settings (the keys of a fresh ``daqp.Model().settings``) and their kinds."""
    import daqp

    return {name: kind_of(value) for name, value in daqp.Model().settings.items()}


#: What other solvers' iteration and tolerance settings are called in DAQP.
DAQP_RENAMED = {"max_iter": "iter_limit", "max_iterations": "iter_limit", "eps_abs": "primal_tol"}


@functools.cache
def osqp_settings() -> dict[str, str]:
    """OSQP's settings (the fields of its default ``OSQPSettings``) and their kinds.

    OSQP keeps its flags (``polishing``, ``verbose``...) as C ints, so they are
    integers here, and True/False pass as 1/0.
    """
    import osqp

    ext = osqp.OSQP().ext
    defaults = ext.OSQPSettings()
    ext.osqp_set_default_settings(defaults)
    out = {
        name: kind_of(getattr(defaults, name))
        for name in dir(defaults)
        if not name.startswith("_") and not callable(getattr(defaults, name))
    }
    # Names OSQP's Python interface translates itself before setting the fields.
    out.update({"solver_type": ANY, "cg_preconditioner": ANY, "polish": FLAG, "warm_start": FLAG})
    return out


def check_osqp_values(backend: str, settings: Mapping[str, Any]) -> None:
    """Let OSQP's own validation judge the values, on a one-variable problem, at construction.

    OSQP checks ranges (``eps_abs >= 0``, ``0 < alpha < 2``...) only in its
    setup, with a bare exception and the reason printed from C; here the
    reason is caught and raised as a :class:`BackendSettingError`.
    """
    import numpy as np
    import osqp
    from scipy import sparse

    from ._quiet import c_stdout_captured

    one = sparse.csc_matrix(np.eye(1))
    printed: list[str] = []
    try:
        with c_stdout_captured(printed):
            osqp.OSQP().setup(one, np.zeros(1), one, -np.ones(1), np.ones(1), **settings)
    except Exception as exc:  # OSQPException, or an AssertionError on solver_type
        reasons = [ln.split(":", 1)[1].strip() for ln in printed if "validate_settings" in ln]
        if isinstance(exc, AssertionError):  # OSQP's Python layer asserts on these two
            reasons.append(
                "solver_type must be 'direct' or 'indirect', cg_preconditioner None or 'diagonal'"
            )
        why = "; ".join(reasons) or f"{type(exc).__name__} {exc}".strip()
        raise BackendSettingError(
            f"backend {backend!r} refuses its settings: {why} (settings given: "
            f"{', '.join(f'{k}={v!r}' for k, v in settings.items())})"
        ) from exc


@functools.cache
def proxqp_settings() -> dict[str, str]:
    """ProxQP's dense settings (attributes of a ``proxqp.dense.QP``'s settings) and kinds."""
    from proxsuite import proxqp

    st = proxqp.dense.QP(1, 0, 0).settings
    return {
        name: kind_of(getattr(st, name))
        for name in dir(st)
        if not name.startswith("_") and not callable(getattr(st, name))
    }


#: Solvers qpsolvers wraps that take no settings at all.
NO_SETTINGS = frozenset({"quadprog"})


#: What qpsolvers itself reads for these solvers besides the solver's settings.
_QPSOLVERS_OWN = {"verbose": FLAG}
_QPSOLVERS_EXTRA = {"proxqp": {"backend": ANY}}


def qpsolvers_settings(solver: str) -> dict[str, str] | None:
    """Settings of a solver behind qpsolvers, or None when taskqp does not know them.

    taskqp knows the solvers it also has a native backend for, and those with
    no settings (quadprog); any other solver's settings go to it unchecked.
    """
    known = {"daqp": daqp_settings, "osqp": osqp_settings, "proxqp": proxqp_settings}
    if solver in NO_SETTINGS:
        return dict(_QPSOLVERS_OWN)
    make = known.get(solver)
    if make is None:
        return None
    return {**make(), **_QPSOLVERS_OWN, **_QPSOLVERS_EXTRA.get(solver, {})}
