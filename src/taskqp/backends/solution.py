"""What a backend hands back for one QP: the point, the solver's multipliers, status and effort.

:meth:`~taskqp.backends.backend.Backend.solve_prepared` returns a
:class:`QPSolution`; :meth:`~taskqp.backends.backend.Backend.solution` checks it
(:func:`taskqp.backends.checks.check_solution`) before anyone sees it, and
:meth:`~taskqp.backends.backend.Backend.solve` returns its ``x``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(slots=True)
class QPSolution:
    """One backend's answer to one QP.

    Multipliers follow one convention for every backend: with them,
    ``H x + g + A_eqᵀ y_eq + Cᵀ z_in + z_box = 0``, and an inequality multiplier
    is positive on an active upper side, negative on an active lower side,
    zero on an inactive row. A backend whose solver does not report them
    leaves them None; when it does, the shared check holds a first-order
    backend's answer to the KKT conditions with them.

    Attributes:
        x: The solution (size n).
        y_eq: Multipliers of ``A_eq x = b_eq`` (size of ``b_eq``), or None.
        z_in: Multipliers of ``l ≤ C x ≤ u`` (one per row of ``C``), or None.
        z_box: Multipliers of ``lb ≤ x ≤ ub`` (size n), or None (also when the
            QP has no bounds).
        status: The solver's own word for the outcome (``"optimal"``...).
        iterations: Iterations the solver reported, or None.
    """

    x: np.ndarray
    y_eq: np.ndarray | None = None
    z_in: np.ndarray | None = None
    z_box: np.ndarray | None = None
    status: str = "optimal"
    iterations: int | None = None
