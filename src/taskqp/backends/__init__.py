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
- any backend registered with :func:`register_backend` (see
  :mod:`taskqp.backends.registry` and the guide "Add a backend").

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

from .backend import Backend
from .factory import get_backend, install_hint
from .hints import ALL_EXTRA_SOLVERS, PIP_PACKAGES
from .qp import QP, DenseQP
from .registry import (
    DEFAULT_BACKEND,
    available_solvers,
    fallback_backends,
    register_backend,
    unregister_backend,
)
from .solution import QPSolution


def _load_builtin() -> None:
    """Import every public module of this package: each backend module registers."""
    import importlib
    import pkgutil

    for info in pkgutil.iter_modules(__path__):
        if not info.name.startswith("_"):
            importlib.import_module(f"{__name__}.{info.name}")


_load_builtin()  # every backend module registers its backend when imported

__all__ = [
    "ALL_EXTRA_SOLVERS",
    "DEFAULT_BACKEND",
    "PIP_PACKAGES",
    "QP",
    "Backend",
    "DenseQP",
    "QPSolution",
    "available_solvers",
    "fallback_backends",
    "get_backend",
    "install_hint",
    "register_backend",
    "unregister_backend",
]
