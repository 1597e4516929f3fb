"""Hard limits and constraints gathered into one set every QP formulation honours."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..exceptions import SolverError


@dataclass
class HardSet:
    """``lb ≤ v ≤ ub``, ``E v = d`` and ``l ≤ C v ≤ u``, with a name per row."""

    lb: np.ndarray
    ub: np.ndarray
    E: np.ndarray
    d: np.ndarray
    C: np.ndarray
    l: np.ndarray
    u: np.ndarray
    eq_names: list[str] = field(default_factory=list)
    ineq_names: list[str] = field(default_factory=list)
    box: Any = None
    _has_box: bool | None = None
    model: Any = None  # for joint names in reports (None in joint space)
    _bounded: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def bounded_box(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(indices, lb[indices], ub[indices])`` of the bounded velocity entries."""
        if self._bounded is None:
            idx = (
                np.flatnonzero(np.isfinite(self.lb) | np.isfinite(self.ub))
                if self.has_box
                else np.zeros(0, dtype=np.intp)
            )
            self._bounded = (idx, self.lb[idx], self.ub[idx])
        return self._bounded

    @property
    def nv(self) -> int:
        return int(self.lb.size)

    @property
    def has_box(self) -> bool:
        if self._has_box is None:
            self._has_box = bool(np.isfinite(self.lb).any() or np.isfinite(self.ub).any())
        return self._has_box

    def add_inequality(self, C: np.ndarray, l: np.ndarray, u: np.ndarray, names: list[str]) -> None:
        """Append rows ``l ≤ C v ≤ u``, one name per row."""
        self.C = np.vstack([self.C, C])
        self.l = np.concatenate([self.l, l])
        self.u = np.concatenate([self.u, u])
        self.ineq_names += names

    def box_only(self) -> HardSet:
        """The same box and equalities without the inequality rows (they become a level)."""
        return self._with_inequalities(self.C[:0], self.l[:0], self.u[:0], [])

    def copy(self) -> HardSet:
        return self._with_inequalities(
            self.C.copy(), self.l.copy(), self.u.copy(), list(self.ineq_names)
        )

    def _with_inequalities(
        self, C: np.ndarray, l: np.ndarray, u: np.ndarray, names: list[str]
    ) -> HardSet:
        """This box and these equalities (and what is cached about them) with other rows."""
        return HardSet(
            self.lb,
            self.ub,
            self.E,
            self.d,
            C,
            l,
            u,
            list(self.eq_names),
            names,
            self.box,
            self._has_box,
            self.model,
            self._bounded,
        )

    def inequality_violation(self, v: np.ndarray) -> float:
        """Largest violation of the box and the inequality rows at ``v`` (0 if none)."""
        worst = 0.0
        if self.has_box and v.size:
            worst = max(worst, float((self.lb - v).max()), float((v - self.ub).max()))
        if self.C.shape[0]:
            worst = max(worst, row_violation(self.C @ v, self.l, self.u))
        return worst

    def unit_violation(self, v: np.ndarray) -> float:
        """As :meth:`inequality_violation`, the rows measured per unit row norm."""
        worst = 0.0
        if self.has_box and v.size:
            worst = max(worst, float((self.lb - v).max()), float((v - self.ub).max()))
        if self.C.shape[0]:
            worst = max(worst, unit_violation(self.C, self.l, self.u, v))
        return worst

    def touches(self, v: np.ndarray, tol: float) -> bool:
        """True if ``v`` is within ``tol (1 + max|v|)`` of a box side or an inequality row side."""
        if not v.size:
            return False
        near = tol * (1.0 + float(np.abs(v).max()))
        if self.has_box and ((v - self.lb).min() <= near or (self.ub - v).min() <= near):
            return True
        if self.C.shape[0]:
            Cv = self.C @ v
            return bool((Cv - self.l).min() <= near or (self.u - Cv).min() <= near)
        return False

    def ensure_holds(self, v: np.ndarray, backend: Any, equalities: bool = False) -> None:
        """Raise :class:`SolverError` if ``v`` breaks the box or a hard inequality row
        (and, with ``equalities``, a hard equality) beyond the backend's tolerance.

        The last line of defence: a backend's answer that passed its own checks
        but breaks a hard limit never reaches the robot.
        """
        tol = max(1e-9, 10 * backend.tolerance)
        scale = 1.0 + float(np.max(np.abs(v), initial=0.0))
        worst = self.unit_violation(v)
        eq = 0.0
        if equalities and self.E.shape[0]:
            # Per unit row norm, as the inequality rows: a row of 1e9 rounds to 1e-7.
            eq = unit_violation(self.E, self.d, self.d, v)
        if worst > tol * scale or eq > max(tol, 1e-7) * scale:
            broken = f"a hard limit by {worst:.3g}" if worst > tol * scale else ""
            if eq > max(tol, 1e-7) * scale:
                broken += (" and " if broken else "") + f"a hard constraint by {eq:.3g}"
            raise SolverError(
                f"backend {backend.name!r} returned a velocity that breaks {broken} "
                f"(tolerance {tol:.1g}); no velocity is returned. Try an active-set backend "
                "(solver='daqp' or 'quadprog')",
                backend=backend.name,
                status="limit violated" if worst > tol * scale else "constraint violated",
            )

    def active(self, v: np.ndarray, tol: float = 1e-9) -> list[str]:
        """Names of the box sides and inequality rows that hold with equality at ``v``."""
        out: list[str] = []
        if self.has_box:
            joint = _joint_names(self.model, self.nv)
            lower_src = getattr(self.box, "lower_source", None)
            upper_src = getattr(self.box, "upper_source", None)
            for i in np.flatnonzero(np.abs(v - self.lb) <= tol):
                src = lower_src[i] if lower_src is not None else None
                out.append(f"{joint[i]} at lower bound" + (f" ({src})" if src else ""))
            for i in np.flatnonzero(np.abs(v - self.ub) <= tol):
                src = upper_src[i] if upper_src is not None else None
                out.append(f"{joint[i]} at upper bound" + (f" ({src})" if src else ""))
        if self.C.shape[0]:
            Cv = self.C @ v
            for i in np.flatnonzero((np.abs(Cv - self.l) <= tol) | (np.abs(Cv - self.u) <= tol)):
                out.append(f"{self.ineq_names[i]} row {i}")
        return out


def unit_rows(
    A: np.ndarray, lower: np.ndarray, upper: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``lower ≤ A v ≤ upper`` with each row and its sides divided by the row's norm.

    The same velocities keep the rows; how far one is outside is then measured in
    units of a unit row, whatever scale the task wrote it in. Returns the rows, the
    sides and the norms (1 for a zero row, which is left as it is).
    """
    norms = np.sqrt(np.einsum("ij,ij->i", A, A)) if A.shape[0] else np.ones(0)
    norms = np.where((norms > 0.0) & np.isfinite(norms), norms, 1.0)
    return A / norms[:, None], lower / norms, upper / norms, norms


def unit_violation(A: np.ndarray, lower: np.ndarray, upper: np.ndarray, v: np.ndarray) -> float:
    """Largest violation of ``lower ≤ A v ≤ upper`` per unit row norm (0 if it holds).

    A row of norm below 1 is measured in its own units instead: a collision row of
    norm 0.02 (a pair the joints barely move) that a step misses by 3e-9 m/s is held
    for any robot, though per unit norm that is 1.5e-7. The solvers themselves
    equilibrate every hard row (:func:`unit_rows`), so a row written far smaller
    than 1 is still solved as a unit row; this measure only judges the answer.
    """
    if not A.shape[0]:
        return 0.0
    norms = np.sqrt(np.einsum("ij,ij->i", A, A))
    norms = np.where(np.isfinite(norms), np.maximum(norms, 1.0), 1.0)
    return row_violation((A @ v) / norms, lower / norms, upper / norms)


def clip_to_box(v: np.ndarray, lb: np.ndarray, ub: np.ndarray, tol: float) -> None:
    """Put entries of ``v`` past a box side by at most ``tol (1 + max|v|)`` on it (in place).

    Rounding of a sum of large terms (``v = v* + B x``) leaves an entry past a side by
    about ``ε max|v|``, which is much for a side of 1e-9; a larger excess is left for
    the checks to report.
    """
    if not v.size:
        return
    slop = tol * (1.0 + float(np.max(np.abs(v))))
    low = (v < lb) & (lb - v <= slop)
    high = (v > ub) & (v - ub <= slop)
    if low.any() or high.any():
        v[low] = lb[low]
        v[high] = ub[high]


def row_violation(Av: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> float:
    """Largest amount by which ``lower ≤ Av ≤ upper`` fails (0 if it holds or has no rows)."""
    if not Av.size:
        return 0.0
    return max(0.0, float((lower - Av).max()), float((Av - upper).max()))


def _joint_names(model: Any, nv: int) -> list[str]:
    """``joint3 (v[2])`` per tangent index, or ``v[i]`` without a model."""
    names = [f"v[{i}]" for i in range(nv)]
    if model is None:
        return names
    for j in range(1, model.njoints):
        joint = model.joints[j]
        for k in range(joint.nv):
            i = joint.idx_v + k
            suffix = f"[{k}]" if joint.nv > 1 else ""
            names[i] = f"{model.names[j]}{suffix} (v[{i}])"
    return names
