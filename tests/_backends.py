"""Backend names the parametrized suites run, read from the registry (installed ones only).

A backend added to taskqp (or registered before the tests are collected) joins
every suite that runs these lists, with nothing to edit here.
"""

from taskqp import kernel
from taskqp.backends import fallback_backends
from taskqp.backends.registry import registered_backends

#: ``["kernel"]`` when the compiled extension imports (always after ``pip install``).
KERNEL = [kernel.NAME] if kernel.available() else []

#: Every registered backend installed here, in preference order (kernel, daqp, proxqp, osqp).
REGISTERED = [entry.name for entry in registered_backends()]

#: Registered exact (active-set) backends: the ones that must solve what is solvable.
REGISTERED_EXACT = [entry.name for entry in registered_backends() if entry.exact]

#: Exact backends: the registered ones and qpsolvers' active-set solvers (quadprog...),
#: each once, in the order the cascade falls back on them.
EXACT = fallback_backends()

#: First-order backends (results within their tolerance): the registered ones.
FIRST_ORDER = [entry.name for entry in registered_backends() if not entry.exact]
