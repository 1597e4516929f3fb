"""Closed-form null-space formulations (no inequalities, no limits).

``recursive`` is the strict k-level recursion (Siciliano & Slotine 1991):

    v₁ = J₁⁺ b₁,                 N₁ = I − J₁⁺ J₁
    v_k = v_{k−1} + (J_k N_{k−1})⁺ (b_k − J_k v_{k−1})
    N_k = N_{k−1} − (J_k N_{k−1})⁺ (J_k N_{k−1})

With level 2 a :class:`~taskqp.GradientTask` (rows ``v ≈ −α Σ wᵢ∇Hᵢ``) it is
exactly Liégeois' gradient-projection law ``v = J⁺ẋ − α (I − J⁺J) Σ wᵢ ∇Hᵢ``
(docs/theory.rst).

``successive`` is the successive-projection formula

    v = J₁⁺ b₁ + N₁ J₂⁺ b₂ + N₁ N₂ J₃⁺ b₃ + …,   N_k = I − J_k⁺ J_k

It projects each level's *own* minimum-norm solution, so level k is realised
only when its row space is orthogonal to those above; when tasks couple it
misses a feasible level k (and ``N₁ N₂`` is not a projector). Kept as a named
variant for comparison, not as the reference.

Each level's rows are stacked with their costs (``diag(c) A``, ``c ∘ b``), so a
level with several tasks is solved in the weighted least-squares sense.
"""

from __future__ import annotations

import numpy as np

from .._lapack import lapack
from ..configuration import AnyConfiguration
from ..exceptions import UnsupportedError
from ..linalg import DEFAULT_EPS, _check_eps, damped_pinv, truncated_pinv
from ..problem.layout import ProblemLayout, fill_layout
from ..stack import Stack
from .spec import FormulationSpec


def _check_equalities(stack: Stack) -> None:
    for level in stack:
        if level.has_inequalities:
            names = [t.name for t in level.tasks if t.is_inequality]
            raise UnsupportedError(
                f"the closed-form null-space law cannot honour inequality tasks ({names} in "
                f"{level.label}); use method='lexicographic' or 'weighted'"
            )


def solve_nullspace(
    stack: Stack,
    configuration: AnyConfiguration,
    dt: float,
    eps: float = DEFAULT_EPS,
    damping: float = 0.0,
    variant: str = "recursive",
) -> np.ndarray:
    """Joint velocity (nv) from the closed-form law.

    Args:
        stack: Levels of equality tasks.
        configuration: Current configuration (or joint-space vector).
        dt: Control period (s).
        eps: Singular values at or below ``eps`` are not inverted (truncated SVD).
        damping: If > 0, each level's increment uses the damped inverse
            ``σ/(σ² + λ²)`` instead (bounded near singularities); projectors
            stay truncated.
        variant: ``"recursive"`` (reference) or ``"successive"`` (comparison only).
    """
    spec = FormulationSpec(stack, eps=eps, damping=damping)
    return NullSpaceLaw(spec, variant).solve(configuration, dt)


class NullSpaceLaw:
    """The closed-form law kept by a :class:`~taskqp.Solver` (``method="nullspace"``).

    Args:
        spec: The stack (no limits, no constraints), ``eps`` and ``damping`` (None: 0).
        variant: ``"recursive"`` (reference) or ``"successive"`` (comparison only).
    """

    def __init__(self, spec: FormulationSpec, variant: str = "recursive") -> None:
        self.spec = spec
        self.variant = variant
        #: The rows of the last step (made at the first solve).
        self.layout: ProblemLayout | None = None
        # The law's SVDs use scipy's LAPACK, imported lazily (``import taskqp`` stays
        # light): pay that import (~0.3 s) here, with the rest of the set-up, rather
        # than in the first control step.
        lapack()

    def solve(self, configuration: AnyConfiguration, dt: float) -> np.ndarray:
        """Joint velocity (nv) at ``configuration`` for control period ``dt`` (s)."""
        spec, variant = self.spec, self.variant
        eps = _check_eps(spec.eps)
        damping = float(spec.damping or 0.0)
        _check_equalities(spec.stack)
        if variant not in ("recursive", "successive"):
            raise UnsupportedError(
                f"unknown null-space variant {variant!r}: 'recursive' or 'successive'"
            )
        # Every task writes its own rows (no kernel frame batch): the closed form is
        # the reference of the QP formulations, independent of the compiled code.
        layout = self.layout = fill_layout(self.layout, spec, configuration, dt, kernel_rows=False)
        nv = configuration.nv
        v = np.zeros(nv)
        N = np.eye(nv)
        # The only hard rows here are a robot's coupled mimic joints (the Solver refuses
        # user constraints): consistent equalities, so a first level of their own holds
        # them exactly, as a hard constraint would.
        hard = [(layout.E, layout.d)] if layout.E.shape[0] else []
        for k in range(-len(hard), layout.levels):
            A, b = hard[0] if k < 0 else layout.level(k).weighted
            if A.shape[0] == 0:
                continue
            damp = damping if k >= 0 else 0.0  # a damped hard level would not hold exactly
            if variant == "recursive":
                M = A @ N
                Mp = truncated_pinv(M, eps)
                v = v + (damped_pinv(M, damp) if damp > 0 else Mp) @ (b - A @ v)
                N = N - Mp @ M
            else:
                Ap = truncated_pinv(A, eps)
                v = v + N @ ((damped_pinv(A, damp) if damp > 0 else Ap) @ b)
                N = N @ (np.eye(nv) - Ap @ A)
        return v
