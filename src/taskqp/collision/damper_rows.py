"""The collision task's rows: the velocity damper of the pairs inside the influence distance.

One row per pair (docs/theory, eq-damper and eq-damper-rate)::

    ḋ = nᵀ (J₂(p₂) − J₁(p₁)) v ≥ −ξ (d − dₛ) / (dᵢ − dₛ)

:func:`damper_rows` is the readable reference; :data:`write_damper_rows` is the
compiled kernel's twin (``cpp/collision/damper_rows.cpp``) when the kernel is built, and
the tests hold the two together.
"""

from __future__ import annotations

import numpy as np

from .. import kernel

#: Component orders for a row-wise cross product: (a × b)ᵢ = a₍ᵢ₊₁₎ b₍ᵢ₊₂₎ − a₍ᵢ₊₂₎ b₍ᵢ₊₁₎.
_NEXT = np.array([1, 2, 0])
_PREVIOUS = np.array([2, 0, 1])


def damper_rows(
    normals: np.ndarray,
    points: np.ndarray,
    J_world: np.ndarray,
    support_difference: np.ndarray,
    pairs: np.ndarray,
    distances: np.ndarray,
    ds: float,
    di: float,
    xi: float,
    A: np.ndarray,
    lower: np.ndarray,
) -> None:
    """Write the damper rows of ``pairs`` into ``A[:m]`` and ``lower[:m]`` (eq-damper).

    ``normals`` and ``points`` (m x 3) are coal's unit normals and first nearest
    points, ``J_world`` Pinocchio's world-axes joint Jacobian (``data.J``, 6 x nv)
    and ``support_difference`` the scene's ±1/0 column mask per pair. This is the
    readable reference; the compiled kernel's ``damper_rows`` (the one the task
    uses when the kernel is built) is held to it by the tests.
    """
    m = len(pairs)
    # eq-damper-rate: [n; p × n]ᵀ J^W on each side. p₂ − p₁ = d n is parallel to n, so
    # p₁ × n = p₂ × n: both sides share one row w = [n; p₁ × n], and the rate is
    # (w J^W) masked by the second side's support minus the first's.
    w = np.empty((m, 6))
    w[:, :3] = normals
    # p × n, componentwise (np.cross costs ~20 µs in its checks at this size)
    w[:, 3:] = points[:, _NEXT] * normals[:, _PREVIOUS] - points[:, _PREVIOUS] * normals[:, _NEXT]
    np.multiply(w @ J_world, support_difference[pairs], out=A[:m])
    lower[:m] = -xi * (distances - ds) / (di - ds)  # eq-damper


#: The rows as the scene writes them: the kernel's when it is built, else the reference.
write_damper_rows = kernel.module().damper_rows if kernel.available() else damper_rows
