"""What to say when a solver is missing: the pip package that brings it, the names nearest.

Both the registry and the qpsolvers backend raise these messages; they live
here, below both, so neither has to import the other for its wording.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable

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


def pip_hint(solver: str) -> str:
    """``"; install it with `pip install clarabel` (or `taskqp[all]`)"``, or ``""``.

    Args:
        solver: A solver's name as qpsolvers spells it (lower case, no prefix).
    """
    package = PIP_PACKAGES.get(solver)
    if package is None:
        return ""
    extra = ' (or `pip install "taskqp[all]"`)' if solver in ALL_EXTRA_SOLVERS else ""
    return f"; install it with `pip install {package}`{extra}"


def nearest_names(key: str, names: Iterable[str]) -> str:
    """``" (did you mean 'daqp'?)"`` for the names nearest ``key`` (difflib), or ``""``.

    ``key`` itself is left out: a known but uninstalled name gets the install
    hint instead.
    """
    key = key.lower()
    candidates = sorted(set(names) - {key})
    near = difflib.get_close_matches(key, candidates, n=3, cutoff=0.6)
    return f" (did you mean {' or '.join(repr(n) for n in near)}?)" if near else ""
