"""Random configurations within the joint limits, for restarts and random starts."""

from __future__ import annotations

import numpy as np

from ..robot import Robot


def bounded_joints(robot: Robot) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(idx_q, lower, upper)`` of the one-DoF joints whose both limits are finite."""
    model = robot.model
    idx: list[int] = []
    for j in range(1, model.njoints):
        joint = model.joints[j]
        if joint.nq == 1 and joint.nv == 1:
            idx.append(int(joint.idx_q))
    iq = np.array(idx, dtype=int)
    lo = np.asarray(model.lowerPositionLimit, dtype=float)[iq]
    hi = np.asarray(model.upperPositionLimit, dtype=float)[iq]
    # URDFs write "no limit" as huge numbers; those joints are not sampled.
    keep = np.isfinite(lo) & np.isfinite(hi) & (hi - lo < 1e3) & (hi >= lo)
    return iq[keep], lo[keep], hi[keep]


def sample_configuration(
    robot: Robot, rng: np.random.Generator, q_ref: np.ndarray | None = None
) -> np.ndarray:
    """A configuration drawn uniformly within the limits (nq).

    One-DoF joints with two finite limits are drawn uniformly between them (rad or
    m); every other entry (a floating base, continuous joints, unlimited joints)
    keeps its value in ``q_ref`` (default the robot's ``q0``).
    """
    q = np.array(robot.q0 if q_ref is None else q_ref, dtype=float)
    iq, lo, hi = bounded_joints(robot)
    q[iq] = rng.uniform(lo, hi)
    return q
