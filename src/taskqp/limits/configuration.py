"""Joint position limits as bounds on the joint velocity over one control period."""

from __future__ import annotations

import difflib
from typing import Any

import numpy as np

from .._joints import finite_or_inf, one_dof_indices
from .._validation import check_dt, first_crossed, plain
from ..configuration import AnyConfiguration
from ..exceptions import LimitError
from .limit import Limit, reject_model

#: How far past a limit (rad or m) a joint must be to count as outside: integration
#: lands a joint on its limit to rounding, which is not worth a report.
OUTSIDE_TOLERANCE = 1e-9


class OutsideLimitsWarning(UserWarning):
    """A :class:`~taskqp.Solver` was asked to solve at a configuration outside its
    joint position limits (warned once per solver; ``last_result.outside_limits``
    names the joints at every step)."""


def _limit_array(value: Any, what: str) -> np.ndarray:
    arr = np.array(value, dtype=float).reshape(-1)
    if np.any(np.isnan(arr)):
        raise LimitError(
            f"ConfigurationLimit: {what} holds NaN at index "
            f"{np.flatnonzero(np.isnan(arr)).tolist()}; use ±inf for no limit"
        )
    return arr


_KEYWORDS = ("gain", "q_min", "q_max")


def _unknown_keywords(given: dict[str, Any]) -> str:
    """Why ``ConfigurationLimit(**given)`` is refused: Pink's spelling, or the nearest name."""
    names = ", ".join(repr(k) for k in sorted(given))
    if "config_limit_gain" in given:
        return (
            "ConfigurationLimit takes no model and no config_limit_gain (Pink's "
            "ConfigurationLimit(model, config_limit_gain)): taskqp's limits read the model "
            "from the configuration at each solve, and the gain is gain=. Write "
            f"ConfigurationLimit(gain={plain(given['config_limit_gain'])})"
        )
    near = [m for k in given for m in difflib.get_close_matches(k, _KEYWORDS, n=1)]
    hint = f"; did you mean {', '.join(repr(n) for n in near)}?" if near else ""
    return f"ConfigurationLimit got unknown keyword(s) {names}; it takes gain, q_min, q_max{hint}"


class ConfigurationLimit(Limit):
    """``gain (q_min − q)/dt ≤ v ≤ gain (q_max − q)/dt`` on one-DoF joints (rad/s or m/s).

    With ``gain < 1`` a joint approaches its limit geometrically (it covers at
    most that fraction of the remaining distance per step) instead of reaching
    it in one step. Free-flyer and continuous joints, and sides with no finite
    limit, stay free. When ``q`` is already past a limit the bound asks for a
    velocity back inside; :func:`~taskqp.limits.velocity_box` keeps such a
    bound inside the velocity and acceleration limits, so the QP stays feasible.

    Args:
        gain: Fraction of the distance to the limit allowed per step, in (0, 1].
        q_min, q_max: Position limits (size nq; ±inf where free). Default: the
            model's. Required when the configuration is a plain joint vector.

    There is no model argument (Pink's ``ConfigurationLimit(model,
    config_limit_gain)``): the model comes from the configuration, and a model
    passed first, or Pink's ``config_limit_gain=``, is refused with the spelling to use.

    Raises:
        LimitError: gain outside (0, 1], NaN in a limit, q_min > q_max, or a
            keyword other than gain, q_min and q_max.
    """

    name = "configuration"
    precedence = 2
    #: compute_bounds returns new float64 arrays every call (the box keeps them).
    fresh_bounds = True

    def __init__(
        self, gain: float = 0.5, q_min: Any = None, q_max: Any = None, **pink: Any
    ) -> None:
        if pink:
            raise LimitError(_unknown_keywords(pink))
        reject_model(gain, "ConfigurationLimit", "ConfigurationLimit(gain=0.5)")
        try:
            value = float(gain)
        except (TypeError, ValueError) as exc:
            raise LimitError(f"ConfigurationLimit gain must be a number, got {gain!r}") from exc
        gain = value
        if not np.isfinite(gain) or not 0.0 < gain <= 1.0:
            raise LimitError(
                f"ConfigurationLimit gain must be in (0, 1], got {plain(gain)}; 0.5 halves the "
                "distance to a limit per step at most"
            )
        if (q_min is None) != (q_max is None):
            raise LimitError("ConfigurationLimit: pass both q_min and q_max, or neither")
        self.gain = gain
        self.q_min: np.ndarray | None = None
        self.q_max: np.ndarray | None = None
        if q_min is not None and q_max is not None:
            lo, hi = _limit_array(q_min, "q_min"), _limit_array(q_max, "q_max")
            if lo.size != hi.size:
                raise LimitError(
                    f"ConfigurationLimit: q_min has {lo.size} entries, q_max {hi.size}"
                )
            self._check_order(lo, hi, [f"q[{i}]" for i in range(lo.size)])
            self.q_min, self.q_max = lo, hi
        self._cache: tuple[int, np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None

    @staticmethod
    def _check_order(lo: np.ndarray, hi: np.ndarray, names: list[str]) -> None:
        i = first_crossed(lo, hi)
        if i is not None:
            raise LimitError(
                f"ConfigurationLimit: joint {names[i]!r} has q_min {lo[i]:.6g} > q_max "
                f"{hi[i]:.6g}; fix the limits (URDF or the arrays passed)"
            )

    def _limits(
        self, configuration: AnyConfiguration
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(idx_q, idx_v, q_min, q_max)`` restricted to one-DoF joints, cached per model."""
        key = id(configuration.model) if configuration.has_model else -configuration.nq
        if self._cache is not None and self._cache[0] == key:
            return self._cache[1:]
        iq, iv, names = one_dof_indices(configuration)
        if self.q_min is not None and self.q_max is not None:
            if self.q_min.size != configuration.nq:
                raise LimitError(
                    f"ConfigurationLimit: q_min/q_max have {self.q_min.size} entries but the "
                    f"configuration has nq={configuration.nq}"
                )
            lo, hi = self.q_min[iq], self.q_max[iq]
        elif configuration.has_model:
            lo = finite_or_inf(configuration.model.lowerPositionLimit[iq])
            hi = finite_or_inf(configuration.model.upperPositionLimit[iq])
            self._check_order(lo, hi, names)
        else:
            raise LimitError(
                "ConfigurationLimit on a plain joint vector needs explicit limits: "
                "ConfigurationLimit(q_min=..., q_max=...) with nq entries each"
            )
        bounded = np.isfinite(lo) | np.isfinite(hi)
        entry = (iq[bounded], iv[bounded], lo[bounded], hi[bounded])
        self._cache = (key, *entry)
        self._free = np.full(configuration.nv, -np.inf)
        return entry

    def compute_bounds(
        self, configuration: AnyConfiguration, dt: float
    ) -> tuple[np.ndarray, np.ndarray]:
        dt = check_dt(dt)
        iq, iv, q_min, q_max = self._limits(configuration)
        lower, upper = self._free.copy(), -self._free  # ±inf where a joint has no limit
        # An index copy; no need for the defensive copy of .q.
        q = configuration._q[iq]  # type: ignore[attr-defined]
        scale = self.gain / dt
        lower[iv] = scale * (q_min - q)
        upper[iv] = scale * (q_max - q)
        return lower, upper

    def outside_range(self, configuration: AnyConfiguration) -> list[str]:
        """Joints of ``configuration`` outside ``[q_min, q_max]``, as readable entries.

        Each entry reads ``"panda_joint4: q = -3.2 outside [-3.07, -0.0698]"`` (rad
        or m). Empty when every limited joint is within its range.
        """
        iq, _, q_min, q_max = self._limits(configuration)
        q = configuration._q[iq]  # type: ignore[attr-defined]
        tol = OUTSIDE_TOLERANCE
        bad = np.flatnonzero((q < q_min - tol) | (q > q_max + tol))
        if not bad.size:
            return []
        all_q, _, names = one_dof_indices(configuration)
        by_index = dict(zip(all_q.tolist(), names, strict=True))
        return [
            f"{by_index.get(int(iq[i]), f'q[{int(iq[i])}]')}: q = {plain(q[i], 10)} outside "
            f"[{plain(q_min[i], 10)}, {plain(q_max[i], 10)}]"
            for i in bad
        ]

    def __repr__(self) -> str:
        return f"ConfigurationLimit(gain={self.gain})"
