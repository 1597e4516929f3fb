"""Preferred-posture cost: a quadratic distance to a reference posture."""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from .._validation import as_finite_matrix, as_finite_vector
from ..configuration import AnyConfiguration, Configuration
from ..exceptions import ShapeError, TaskDefinitionError
from .cost import Cost


class PostureCost(Cost):
    """``H(q) = ½ (q ⊖ q_ref)ᵀ W (q ⊖ q_ref)`` with gradient ``W (q ⊖ q_ref)``.

    On Euclidean joints ``q ⊖ q_ref = q − q_ref`` and the gradient is the
    textbook ``W (q − q_ref)``. On a free-flyer the gradient includes the Jacobian of
    ``pin.difference`` so it stays exact.

    Args:
        q_ref: Reference configuration (nq), default the robot's ``q0``.
        W: Weight matrix (nv x nv, symmetric positive semidefinite) or its
            diagonal (nv), default identity.
    """

    def __init__(self, q_ref: Any = None, W: Any = None, name: str = "posture") -> None:
        self.q_ref = None if q_ref is None else as_finite_vector(q_ref, "q_ref")
        if W is None:
            self.W = None
        elif np.ndim(W) <= 1:
            w = as_finite_vector(W, "W")
            if np.any(w < 0):
                raise TaskDefinitionError("PostureCost: W's diagonal must be >= 0")
            self.W = np.diag(w)
        else:
            W = as_finite_matrix(W, "W")
            if W.shape[0] != W.shape[1] or not np.allclose(W, W.T, atol=1e-12):
                raise TaskDefinitionError("PostureCost: W must be a symmetric square matrix")
            if np.min(np.linalg.eigvalsh(W)) < -1e-12:
                raise TaskDefinitionError("PostureCost: W must be positive semidefinite")
            self.W = W
        self.name = name

    def _ref(self, configuration: AnyConfiguration) -> np.ndarray:
        if self.q_ref is not None:
            if self.q_ref.size != configuration.nq:
                raise ShapeError(
                    f"PostureCost: q_ref has {self.q_ref.size} entries, nq={configuration.nq}"
                )
            if isinstance(configuration, Configuration):
                configuration.check_turns(self.q_ref, "q_ref")  # degrees, most often
            return self.q_ref
        if isinstance(configuration, Configuration):
            return configuration.robot.q0
        return np.zeros(configuration.nq)

    def _W(self, nv: int) -> np.ndarray:
        if self.W is None:
            return np.eye(nv)
        if self.W.shape != (nv, nv):
            raise ShapeError(f"PostureCost: W has shape {self.W.shape}, expected ({nv}, {nv})")
        return self.W

    def value(self, configuration: AnyConfiguration) -> float:
        d = configuration.difference(self._ref(configuration))
        return float(0.5 * d @ self._W(configuration.nv) @ d)

    def gradient(self, configuration: AnyConfiguration) -> np.ndarray:
        ref = self._ref(configuration)
        d = configuration.difference(ref)
        g = self._W(configuration.nv) @ d
        if isinstance(configuration, Configuration) and configuration.robot.has_floating_base:
            jac = pin.dDifference(configuration.model, ref, configuration.q, pin.ARG1)
            g = jac.T @ g
        return g
