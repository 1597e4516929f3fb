"""Joint-limit avoidance cost (Liégeois' joint-range criterion)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .._joints import one_dof_indices
from .._validation import as_finite_vector
from ..configuration import AnyConfiguration, Configuration
from ..exceptions import LimitError
from .cost import Cost


class JointLimitCost(Cost):
    """``H(q) = Σᵢ ((qᵢ − q_c,ᵢ) / (q_max,ᵢ − q_min,ᵢ))²`` over joints with finite limits.

    Its gradient is ``2 cᵢ (qᵢ − q_c,ᵢ)`` with ``cᵢ = 1 / (q_max,ᵢ − q_min,ᵢ)²``
    (Liégeois 1977); minimised at the centre of each joint's range.

    Args:
        q_min: Lower limits (size nq, rad or m), default the model's.
        q_max: Upper limits (size nq), default the model's.
        q_center: Centre of each range (size nq), default ``(q_min + q_max) / 2``.

    Joints whose range is infinite or empty (free-flyers, continuous joints)
    contribute nothing.
    """

    def __init__(
        self,
        q_min: Any = None,
        q_max: Any = None,
        q_center: Any = None,
        name: str = "joint_limit",
    ) -> None:
        self.q_min = None if q_min is None else as_finite_vector(q_min, "q_min")
        self.q_max = None if q_max is None else as_finite_vector(q_max, "q_max")
        self.q_center = None if q_center is None else as_finite_vector(q_center, "q_center")
        if self.q_min is not None and self.q_max is not None:
            if self.q_min.shape != self.q_max.shape:
                raise LimitError("q_min and q_max must have the same size")
            bad = np.flatnonzero(self.q_min > self.q_max)
            if bad.size:
                raise LimitError(
                    f"JointLimitCost: q_min > q_max at index {bad.tolist()}; swap them"
                )
        self.name = name

    def _terms(self, configuration: AnyConfiguration):
        nq = configuration.nq
        if isinstance(configuration, Configuration):
            lo_m = configuration.model.lowerPositionLimit
            hi_m = configuration.model.upperPositionLimit
        elif self.q_min is None or self.q_max is None:
            raise LimitError("JointLimitCost on a plain joint vector needs q_min and q_max arrays")
        else:
            lo_m = hi_m = None
        lo = self.q_min if self.q_min is not None else np.asarray(lo_m)
        hi = self.q_max if self.q_max is not None else np.asarray(hi_m)
        for arr, label in ((lo, "q_min"), (hi, "q_max")):
            if arr.size != nq:
                raise LimitError(f"JointLimitCost: {label} has {arr.size} entries, nq={nq}")
        center = self.q_center if self.q_center is not None else 0.5 * (lo + hi)
        if center.size != nq:
            raise LimitError(f"JointLimitCost: q_center has {center.size} entries, nq={nq}")
        if self.q_center is not None and isinstance(configuration, Configuration):
            configuration.check_turns(center, "q_center")  # degrees, most often
        iq, iv, _ = one_dof_indices(configuration)
        span = hi[iq] - lo[iq]
        finite = np.isfinite(span) & (span > 0) & (np.abs(span) < 1e100)
        iq, iv, span = iq[finite], iv[finite], span[finite]
        c = 1.0 / span**2
        return iq, iv, c, center[iq]

    def value(self, configuration: AnyConfiguration) -> float:
        iq, _, c, center = self._terms(configuration)
        d = configuration.q[iq] - center
        return float(np.sum(c * d * d))

    def gradient(self, configuration: AnyConfiguration) -> np.ndarray:
        iq, iv, c, center = self._terms(configuration)
        grad = np.zeros(configuration.nv)
        grad[iv] = 2.0 * c * (configuration.q[iq] - center)
        return grad
