"""Joint acceleration limits ``|v − v_prev| ≤ a_max dt`` (a stateful limit)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .._joints import one_dof_indices
from .._validation import as_finite_vector, check_dt
from ..configuration import AnyConfiguration
from ..exceptions import LimitError
from .limit import Limit
from .velocity import positive_limits


class AccelerationLimit(Limit):
    """``v_prev − a_max dt ≤ v ≤ v_prev + a_max dt`` (a_max in rad/s² or m/s²).

    The limit remembers the previous velocity: :meth:`set_previous_velocity`
    after each solve (``tq.Solver`` does it), zero at start and after
    :meth:`reset`.

    Args:
        a_max: A scalar (every one-DoF joint; every entry of a plain joint
            vector) or an array of size nv (every tangent entry, inf where free).

    Raises:
        LimitError: a limit ≤ 0 or NaN.
    """

    name = "acceleration"
    precedence = 1
    #: compute_bounds returns new float64 arrays every call (the box keeps them).
    fresh_bounds = True

    def __init__(self, a_max: Any) -> None:
        self.a_max = positive_limits(a_max, "AccelerationLimit", "a_max", "pass a_max > 0")
        self.v_prev: np.ndarray | None = None

    def set_previous_velocity(self, v: Any) -> None:
        """Velocity (size nv) applied during the last control period."""
        self.v_prev = as_finite_vector(v, "previous velocity").copy()

    def reset(self) -> None:
        """Start again from rest."""
        self.v_prev = None

    def _a_max(self, configuration: AnyConfiguration) -> np.ndarray:
        nv = configuration.nv
        if self.a_max.ndim == 1:
            if self.a_max.size != nv:
                raise LimitError(
                    f"AccelerationLimit: a_max has {self.a_max.size} entries, the "
                    f"configuration has nv={nv}"
                )
            return self.a_max
        out = np.full(nv, np.inf)
        out[one_dof_indices(configuration)[1]] = float(self.a_max)
        return out

    def compute_bounds(
        self, configuration: AnyConfiguration, dt: float
    ) -> tuple[np.ndarray, np.ndarray]:
        dt = check_dt(dt)
        nv = configuration.nv
        if self.v_prev is None:
            v_prev = np.zeros(nv)
        elif self.v_prev.size != nv:
            raise LimitError(
                f"AccelerationLimit: the previous velocity has {self.v_prev.size} entries, the "
                f"configuration has nv={nv}; call reset() when switching robots"
            )
        else:
            v_prev = self.v_prev
        step = self._a_max(configuration) * dt
        return v_prev - step, v_prev + step

    def __repr__(self) -> str:
        return f"AccelerationLimit({self.a_max})"
