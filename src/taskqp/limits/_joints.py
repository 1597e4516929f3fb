"""Model limits read as plain arrays (the joints a limit acts on: taskqp._joints)."""

from __future__ import annotations

import numpy as np

from .._joints import one_dof_indices

__all__ = ["UNLIMITED", "finite_or_inf", "one_dof_indices"]

# Pinocchio stores "no limit" as ±max double; anything this large is treated as no limit.
UNLIMITED = 1e10


def finite_or_inf(values: np.ndarray) -> np.ndarray:
    """Replace Pinocchio's ±max-double "no limit" by ±inf."""
    out = np.array(values, dtype=float)
    out[out >= UNLIMITED] = np.inf
    out[out <= -UNLIMITED] = -np.inf
    return out
