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

from ..configuration import AnyConfiguration
from ..exceptions import UnsupportedError
from ..linalg import DEFAULT_EPS, _check_eps, damped_pinv, truncated_pinv
from ..problem.rows import level_equality_rows
from ..stack import Stack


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
    eps = _check_eps(eps)
    _check_equalities(stack)
    nv = configuration.nv
    v = np.zeros(nv)
    N = np.eye(nv)

    if variant == "recursive":
        for level in stack:
            A, b, _ = level_equality_rows(level, configuration, dt)
            if A.shape[0] == 0:
                continue
            M = A @ N
            Mp = truncated_pinv(M, eps)
            v = v + (damped_pinv(M, damping) if damping > 0 else Mp) @ (b - A @ v)
            N = N - Mp @ M
        return v
    if variant == "successive":
        for level in stack:
            A, b, _ = level_equality_rows(level, configuration, dt)
            if A.shape[0] == 0:
                continue
            Ap = truncated_pinv(A, eps)
            v = v + N @ ((damped_pinv(A, damping) if damping > 0 else Ap) @ b)
            N = N @ (np.eye(nv) - Ap @ A)
        return v
    raise UnsupportedError(f"unknown null-space variant {variant!r}: 'recursive' or 'successive'")
