"""The lexicographic hierarchy handed whole to DAQP's native hierarchical mode.

One DAQP call solves every level: the hard bounds and constraints, then each
level's rows as soft constraints minimised in turn, the leftover freedom going
to the minimum-norm velocity. Within a level DAQP normalises each row before
penalising it, which would silently reweight rows of different norms; each
level's equality rows are therefore first rewritten by
:func:`taskqp.backends.daqp_hierarchy.equalize_rows` into rows of equal norm with the
same least-squares objective. DAQP regularises each level's slack problem
(about 1e-8 relative), so results agree with the cascade to ~1e-7, not to
rounding; no singular-value truncation is applied (``eps`` is ignored).

Inequality rows cannot be rewritten that way: DAQP minimises
``Σ (sᵢ/‖aᵢ‖)²`` over a level's violations ``sᵢ``, the cascade ``Σ (cᵢ sᵢ)²``, and
scaling a row changes neither. The two have the same minimiser only when every
``cᵢ‖aᵢ‖`` of the level is the same and the level has no equality rows (or a
single row); any other level is refused (:func:`_check_weighting`) rather than
solved to a different optimum than the one asked for.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ..configuration import AnyConfiguration
from ..exceptions import SolverError, UnsupportedError
from ..problem.hard import HardSet
from ..problem.layout import LevelView, ProblemLayout, fill_layout
from ..tasks.task import InequalityRows
from .result import LevelReport, SolveResult
from .spec import FormulationSpec

if TYPE_CHECKING:  # for annotations only: the solve functions import it when they run
    from ..backends.daqp_hierarchy import HierarchyLevel

#: Accuracy of DAQP's hierarchical mode as used here (hard level and residuals).
NATIVE_TOLERANCE = 1e-6


class DaqpHierarchy:
    """Lexicographic formulation solved by one native DAQP hierarchical call."""

    method = "lexicographic"

    def __init__(self, spec: FormulationSpec) -> None:
        from ..backends.daqp import DaqpBackend

        name = spec.solver_name
        if name not in (None, "daqp") and not isinstance(name, DaqpBackend):
            raise UnsupportedError(
                f"native_hierarchy=True needs solver='daqp', got {name!r}; drop the option to "
                "use the null-space cascade with any backend"
            )
        self.spec = spec
        self.backend = DaqpBackend()
        self.backend.tolerance = NATIVE_TOLERANCE
        self.last_result: SolveResult | None = None
        #: The rows and bounds of the last step (made at the first solve).
        self.layout: ProblemLayout | None = None

    def solve(self, configuration: AnyConfiguration, dt: float) -> np.ndarray:
        from ..backends.daqp_hierarchy import solve_hierarchy_daqp

        spec = self.spec
        layout = self.layout = fill_layout(self.layout, spec, configuration, dt, kernel_rows=False)
        hard = layout.hard_set(getattr(configuration, "model", None))
        hard_level = _hard_level(hard)
        levels, eq_blocks = [], []
        for k, level in enumerate(spec.stack):
            rows = layout.level(k)
            A, b = rows.weighted
            eq_blocks.append((A, b))
            native = _native_level(level.label, rows, A, b)
            if native is not None:
                levels.append(native)
        v = solve_hierarchy_daqp(
            levels,
            lb=hard.lb if hard.has_box else None,
            ub=hard.ub if hard.has_box else None,
            hard=hard_level,
            n=configuration.nv,
            tolerance=NATIVE_TOLERANCE,
        )
        if not np.all(np.isfinite(v)):
            raise SolverError("daqp hierarchy returned a non-finite velocity", backend="daqp")
        self.last_result = self._result(v, hard, eq_blocks)
        return v

    def _result(
        self, v: np.ndarray, hard: HardSet, eq_blocks: list[tuple[np.ndarray, np.ndarray]]
    ) -> SolveResult:
        """The step's report: each level's residual ``‖A v − b‖`` over its weighted rows."""
        result = SolveResult(v.copy(), self.method, "daqp (native hierarchy)", qp_calls=1)
        for level, (A, b) in zip(self.spec.stack, eq_blocks, strict=True):
            result.levels.append(
                LevelReport(level.label, residual=float(np.linalg.norm(A @ v - b)), used_qp=True)
            )
        result.hard, result.active_tolerance = hard, NATIVE_TOLERANCE
        return result


def _hard_level(hard: HardSet) -> HierarchyLevel | None:
    """The hard constraints as DAQP's hard level (equalities as rows with ``l = u``)."""
    from ..backends.daqp_hierarchy import HierarchyLevel

    hard_rows = np.vstack([hard.E, hard.C])
    if not hard_rows.shape[0]:
        return None
    return HierarchyLevel(
        hard_rows,
        np.concatenate([hard.d, hard.l]),
        np.concatenate([hard.d, hard.u]),
        "constraints",
    )


def _native_level(
    label: str, rows: LevelView, A: np.ndarray, b: np.ndarray
) -> HierarchyLevel | None:
    """One stack level as one DAQP level (None if it has no rows), refused if DAQP would
    weight it otherwise than the cascade.

    ``A, b`` are the level's weighted equality rows; ``rows`` gives its inequality rows.
    """
    from ..backends.daqp_hierarchy import HierarchyLevel, equalize_rows

    inequalities = (
        [InequalityRows(rows.Ai, rows.lower, rows.upper, rows.cost, label)]
        if rows.Ai.shape[0]
        else []
    )
    _check_weighting(label, A, inequalities)
    parts = []
    if A.shape[0]:
        parts.append(equalize_rows(A, b))
    for ineq in inequalities:
        parts.append(HierarchyLevel(ineq.A, ineq.lower, ineq.upper, ineq.name))
    if not parts:
        return None
    return HierarchyLevel(
        np.vstack([p.A for p in parts]),
        np.concatenate([p.lower for p in parts]),
        np.concatenate([p.upper for p in parts]),
        label,
    )


#: Relative spread of ``cᵢ‖aᵢ‖`` within a level that still counts as one weight.
WEIGHT_RTOL = 1e-9


def _check_weighting(label: str, A_eq: np.ndarray, inequalities: list[Any]) -> None:
    """Refuse a level whose inequality rows DAQP would weight otherwise than the cascade.

    Raises:
        UnsupportedError: the level mixes equality and inequality rows, or its
            inequality rows have different ``cᵢ‖aᵢ‖`` (names the level and the fix).
    """
    if not inequalities:
        return
    A = np.vstack([r.A for r in inequalities])
    cost = np.concatenate([np.broadcast_to(r.cost, (r.A.shape[0],)) for r in inequalities])
    weight = cost * np.linalg.norm(A, axis=1)
    weight = weight[weight > 0.0]  # a zero row or a zero cost: constant, no weight to match
    fix = (
        "Drop native_hierarchy=True (the cascade on solver='daqp' solves this stack exactly), "
        "or give that level only inequality rows, each with the cost k/‖aᵢ‖ for one k"
    )
    if A_eq.shape[0] and weight.size:
        raise UnsupportedError(
            f"native_hierarchy=True cannot solve {label} as asked: it mixes equality and "
            "inequality rows, and DAQP's hierarchical mode weights each inequality row by "
            f"1/‖aᵢ‖² against the equality rows, which would move the level's optimum. {fix}"
        )
    if weight.size > 1 and np.ptp(weight) > WEIGHT_RTOL * np.max(weight):
        raise UnsupportedError(
            f"native_hierarchy=True cannot solve {label} as asked: DAQP's hierarchical mode "
            "weights each inequality row's violation by 1/‖aᵢ‖², not by its cost cᵢ, and here "
            f"cᵢ‖aᵢ‖ ranges from {float(np.min(weight)):.3g} to {float(np.max(weight)):.3g}, so "
            f"the level would come out at a different optimum than the cascade's. {fix}"
        )
