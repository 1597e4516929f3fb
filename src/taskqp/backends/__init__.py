"""QP backends, chosen by name.

Names:

- ``"kernel"``: the compiled kernel's dense dual active-set QP (exact); with
  ``method="lexicographic"`` or ``"weighted"``, ``solver=None`` and
  ``solver="kernel"`` run the whole formulation in the kernel instead.
- ``"daqp"``: native DAQP (dense dual active set, exact). **The default** of
  :func:`get_backend` and of the Python formulations (measured fastest among
  the Python backends on small dense problems, ``benchmarks/backends_micro.py``).
- ``"proxqp"`` (alias ``"proxsuite"``): native ProxQP, dense, warm started.
- ``"osqp"``: native OSQP, sparse, updated in place, warm started.
- ``"qpsolvers:<solver>"``: any solver qpsolvers finds installed.
- a plain qpsolvers name with no native backend (``"quadprog"``, ``"clarabel"``,
  ``"piqp"``, ``"highs"`` ...): the same as ``"qpsolvers:<name>"``.

:func:`get_backend` also accepts a :class:`Backend` instance and returns it.

Settings (``get_backend(name, **settings)``, ``Solver(...,
backend_options=...)``) are checked by name and kind when the backend is
made, against the solver's own list where it exposes one (DAQP's settings
dict, OSQP's settings struct, ProxQP's settings object); anything else raises
:class:`~taskqp.exceptions.BackendSettingError`.

What ``Backend.tolerance`` promises: the returned x violates no constraint by
more than ``tolerance · (1 + max |finite rhs|)`` (row violations measured per
unit row norm), and for first-order backends the KKT conditions with the
solver's own multipliers hold to the same relative level; otherwise the
backend raises. It does not bound ``‖x − x*‖`` directly: in directions where
the Hessian's curvature is κ (and no constraint is active) the error can be
``tolerance / κ``, which is large for damping-only directions (κ ~ 1e-9).
Active-set backends (``exact = True``) do not have that problem.

Measured on this machine (``benchmarks/backends_micro.py``, n = 7 / 20 / 38
variables, n/4 equalities, n/2 inequalities, a box; median µs per solve, warm
= same slot, perturbed g): daqp 86 / 104 / 165, quadprog 132 / 200 / 531,
proxqp 218 / 258 / 417, osqp 419 / 762 / 3756; daqp and quadprog agree to
1e-13, proxqp to 1e-9, osqp (polished) to 1e-13. Most of daqp's time at
n = 7 is taskqp's validation, not DAQP (≈ 4 µs).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from ..exceptions import UnknownSolverError
from .backend import QP, Backend
from .qpsolvers import QpsolversBackend
from .qpsolvers import installed as _qpsolvers_installed

#: Backend used when ``solver=None``.
DEFAULT_BACKEND = "daqp"


def _daqp(**options: Any) -> Backend:
    from .daqp import DaqpBackend

    return DaqpBackend(**options)


def _proxqp(**options: Any) -> Backend:
    from .proxsuite import ProxqpBackend

    return ProxqpBackend(**options)


def _kernel(**options: Any) -> Backend:
    from .kernel import KernelBackend

    return KernelBackend(**options)


def _osqp(**options: Any) -> Backend:
    from .osqp import OsqpBackend

    return OsqpBackend(**options)


_NATIVE: dict[str, tuple[str, Callable[..., Backend]]] = {
    "kernel": ("taskqp._kernel", _kernel),
    "daqp": ("daqp", _daqp),
    "proxqp": ("proxsuite", _proxqp),
    "osqp": ("osqp", _osqp),
}
_ALIASES = {"proxsuite": "proxqp"}

#: pip package that brings each solver qpsolvers can drive (name as qpsolvers spells it).
PIP_PACKAGES = {
    "clarabel": "clarabel",
    "piqp": "piqp",
    "highs": "highspy",
    "cvxopt": "cvxopt",
    "ecos": "ecos",
    "scs": "scs",
    "qpalm": "qpalm",
    "gurobi": "gurobipy",
    "mosek": "mosek",
    "daqp": "daqp",
    "proxqp": "proxsuite",
    "osqp": "osqp",
    "quadprog": "quadprog",
}
#: Solvers that ``pip install "taskqp[all]"`` brings beyond the default dependencies.
ALL_EXTRA_SOLVERS = frozenset({"clarabel", "piqp", "highs"})


def install_hint(name: str) -> str:
    """``"; install it with `pip install clarabel` (or `taskqp[all]`)"``, or ``""``."""
    key = _ALIASES.get(name.lower(), name.lower()).removeprefix("qpsolvers:")
    package = PIP_PACKAGES.get(key)
    if package is None:
        return ""
    extra = " (or `pip install \"taskqp[all]\"`)" if key in ALL_EXTRA_SOLVERS else ""
    return f"; install it with `pip install {package}`{extra}"


def _module_installed(module: str) -> bool:
    from importlib.util import find_spec

    if module == "taskqp._kernel":  # built with taskqp, or not: importing it tells
        from .. import kernel

        return kernel.available()

    return find_spec(module) is not None


def available_solvers() -> list[str]:
    """Names :func:`get_backend` accepts here (installed solvers only)."""
    native = [name for name, (module, _) in _NATIVE.items() if _module_installed(module)]
    wrapped = _qpsolvers_installed()
    plain = [s for s in wrapped if s not in _NATIVE]
    return native + plain + [f"qpsolvers:{s}" for s in wrapped]


def get_backend(name: str | Backend | None = None, **options: Any) -> Backend:
    """The backend called ``name`` (None: :data:`DEFAULT_BACKEND`).

    Args:
        name: See the module docstring, or a ready :class:`Backend`.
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
    key = _ALIASES.get(name.lower(), name.lower())
    if key.startswith("qpsolvers:"):
        return QpsolversBackend(key.split(":", 1)[1], **options)
    if key in _NATIVE:
        module, factory = _NATIVE[key]
        if not _module_installed(module):
            raise UnknownSolverError(
                f"solver {name!r} needs the {module!r} package, which is not installed; "
                f"installed: {', '.join(available_solvers())}"
            )
        return factory(**options)
    if key in _qpsolvers_installed():
        return QpsolversBackend(key, **options)
    raise UnknownSolverError(
        f"unknown or uninstalled solver {name!r}; installed: {', '.join(available_solvers())}"
        + install_hint(name)
    )


__all__ = [
    "DEFAULT_BACKEND",
    "QP",
    "Backend",
    "available_solvers",
    "get_backend",
    "install_hint",
]
