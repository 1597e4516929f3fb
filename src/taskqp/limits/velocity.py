"""Joint velocity limits ``|v| ≤ v_max``."""

from __future__ import annotations

from typing import Any

import numpy as np

from .._joints import finite_or_inf, one_dof_indices
from .._validation import plain
from ..configuration import AnyConfiguration
from ..exceptions import LimitError
from .limit import Limit, reject_model


def check_positive_limits(values: np.ndarray, names: list[str], owner: str, hint: str) -> None:
    """Raise :class:`LimitError` on NaN or a limit ≤ 0 (named by joint)."""
    bad = np.flatnonzero(np.isnan(values) | (values <= 0.0))
    if bad.size:
        i = int(bad[0])
        raise LimitError(
            f"{owner}: the limit of {names[i]!r} is {plain(values[i])}, it must be > 0 "
            f"(inf for no limit); {hint}"
        )


def positive_limits(value: Any, owner: str, label: str, hint: str) -> np.ndarray:
    """``value`` as a scalar or vector of limits, each > 0 (inf for none); else LimitError."""
    arr = np.array(value, dtype=float)
    if arr.ndim > 1:
        raise LimitError(f"{owner}: {label} must be a scalar or a vector, got shape {arr.shape}")
    flat = arr.reshape(-1)
    check_positive_limits(flat, [f"v[{i}]" for i in range(flat.size)], owner, hint)
    return arr


class VelocityLimit(Limit):
    """``−v_max ≤ v ≤ v_max`` (rad/s or m/s).

    Args:
        v_max: None: the model's ``velocityLimit`` on one-DoF joints (free-flyer
            and continuous joints free). An array of size nv: those limits on
            every tangent entry (a floating base is then bounded on purpose);
            this also works on a plain joint vector. A scalar: that limit on
            every one-DoF joint (every entry of a plain joint vector).

    There is no model argument (Pink's ``VelocityLimit(model, velocity_limit)``):
    the model comes from the configuration, and a model passed first is
    refused with the spelling to use.

    Raises:
        LimitError: a limit ≤ 0 or NaN, or no limits available.
    """

    name = "velocity"
    precedence = 0
    #: compute_bounds returns new float64 arrays every call (the box keeps them).
    fresh_bounds = True

    def __init__(self, v_max: Any = None, *pink_arguments: Any) -> None:
        reject_model(v_max, "VelocityLimit", "VelocityLimit() or VelocityLimit(v_max=...)")
        if pink_arguments:
            raise LimitError(
                "VelocityLimit takes one argument, v_max (rad/s; size nv, a scalar, or None "
                "for the model's limits); Pink's VelocityLimit(model, velocity_limit) is "
                "VelocityLimit(v_max=velocity_limit) here"
            )
        self.v_max = (
            None
            if v_max is None
            else positive_limits(v_max, "VelocityLimit", "v_max", "pass v_max > 0")
        )
        self._cache: tuple[Any, np.ndarray] | None = None

    def _v_max(self, configuration: AnyConfiguration) -> np.ndarray:
        key = (id(configuration.model) if configuration.has_model else None, configuration.nv)
        if self._cache is not None and self._cache[0] == key:
            return self._cache[1]
        nv = configuration.nv
        out = np.full(nv, np.inf)
        if self.v_max is not None and self.v_max.ndim == 1:
            if self.v_max.size != nv:
                raise LimitError(
                    f"VelocityLimit: v_max has {self.v_max.size} entries, the configuration "
                    f"has nv={nv}"
                )
            out[:] = self.v_max
        else:
            _, iv, names = one_dof_indices(configuration)
            if self.v_max is not None:
                out[iv] = float(self.v_max)
            elif configuration.has_model:
                limits = finite_or_inf(configuration.model.velocityLimit[iv])
                check_positive_limits(
                    limits, names, "VelocityLimit", "set it in the URDF or pass v_max=array"
                )
                out[iv] = limits
            else:
                raise LimitError(
                    "VelocityLimit on a plain joint vector needs explicit limits: "
                    "VelocityLimit(v_max=array of nv entries)"
                )
        self._cache = (key, out)
        return out

    def compute_bounds(
        self, configuration: AnyConfiguration, dt: float
    ) -> tuple[np.ndarray, np.ndarray]:
        v_max = self._v_max(configuration)
        return -v_max, v_max.copy()

    def __repr__(self) -> str:
        if self.v_max is None:
            return "VelocityLimit(model)"
        return f"VelocityLimit(v_max={plain(self.v_max)})"
