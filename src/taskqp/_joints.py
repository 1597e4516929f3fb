"""Which configuration and tangent entries belong to one-DoF joints, and their limits.

Limits, costs and the scenario runner all act on the same joints (revolute and
prismatic: one ``q`` entry and one ``v`` entry); this module is the one place
that finds them, and that reads Pinocchio's "no limit" as infinity.
"""

from __future__ import annotations

import numpy as np

from .configuration import AnyConfiguration

# Pinocchio stores "no limit" as ±max double; anything this large is treated as no limit.
UNLIMITED = 1e10


def finite_or_inf(values: np.ndarray) -> np.ndarray:
    """Replace Pinocchio's ±max-double "no limit" by ±inf."""
    out = np.array(values, dtype=float)
    out[out >= UNLIMITED] = np.inf
    out[out <= -UNLIMITED] = -np.inf
    return out


def one_dof_indices(configuration: AnyConfiguration) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """``(idx_q, idx_v, names)`` of joints with one configuration and one velocity entry.

    Revolute and prismatic joints qualify; free-flyers, spherical and continuous
    joints (``nq = 2``) do not. In joint space (no model) every index qualifies
    and is named ``"q[i]"``.
    """
    if not configuration.has_model:
        idx = np.arange(configuration.nq)
        return idx, idx, [f"q[{i}]" for i in idx]
    model = configuration.model
    iq, iv, names = [], [], []
    for j in range(1, model.njoints):
        joint = model.joints[j]
        if joint.nq == 1 and joint.nv == 1:
            iq.append(joint.idx_q)
            iv.append(joint.idx_v)
            names.append(str(model.names[j]))
    return np.array(iq, dtype=int), np.array(iv, dtype=int), names
