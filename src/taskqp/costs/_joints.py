"""Index maps between configuration and tangent entries of one-DoF joints."""

from __future__ import annotations

import numpy as np

from ..configuration import AnyConfiguration, Configuration


def scalar_joint_indices(configuration: AnyConfiguration) -> tuple[np.ndarray, np.ndarray]:
    """``(idx_q, idx_v)`` of joints with one configuration and one velocity entry.

    In joint space (no model) every index is such a joint.
    """
    if not isinstance(configuration, Configuration):
        idx = np.arange(configuration.nq)
        return idx, idx
    model = configuration.model
    iq, iv = [], []
    for j in range(1, model.njoints):
        joint = model.joints[j]
        if joint.nq == 1 and joint.nv == 1:
            iq.append(joint.idx_q)
            iv.append(joint.idx_v)
    return np.array(iq, dtype=int), np.array(iv, dtype=int)
