"""Random configurations within the joint limits, for restarts and random starts."""

from __future__ import annotations

import weakref
from functools import partial

import numpy as np

from ..exceptions import InvalidInputError
from ..robot import Robot

#: bounded_joints by model: (the model, its limits' bytes, the answer); see there.
_BOUNDS: dict[int, tuple[weakref.ref, bytes, tuple[np.ndarray, np.ndarray, np.ndarray]]] = {}


def _forget(key: int, _: object) -> None:
    _BOUNDS.pop(key, None)


def bounded_joints(robot: Robot) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(idx_q, lower, upper)`` of the one-DoF joints whose both limits are finite.

    Every solve and every random start reads them: kept per model object (read-only
    arrays), made again when its position limits are edited.
    """
    model = robot.model
    lower, upper = model.lowerPositionLimit, model.upperPositionLimit
    stamp = lower.tobytes() + upper.tobytes()
    key = id(model)
    entry = _BOUNDS.get(key)
    if entry is not None and entry[0]() is model and entry[1] == stamp:
        return entry[2]
    idx: list[int] = []
    for j in range(1, model.njoints):
        joint = model.joints[j]
        if joint.nq == 1 and joint.nv == 1:
            idx.append(int(joint.idx_q))
    iq = np.array(idx, dtype=int)
    lo = np.asarray(lower, dtype=float)[iq]
    hi = np.asarray(upper, dtype=float)[iq]
    # URDFs write "no limit" as huge numbers; those joints are not sampled.
    keep = np.isfinite(lo) & np.isfinite(hi) & (hi - lo < 1e3) & (hi >= lo)
    out = (iq[keep], lo[keep], hi[keep])
    for a in out:
        a.setflags(write=False)
    _BOUNDS[key] = (weakref.ref(model, partial(_forget, key)), stamp, out)
    return out


def sample_configuration(
    robot: Robot,
    rng: np.random.Generator,
    q_ref: np.ndarray | None = None,
    spread: float = 1.0,
) -> np.ndarray:
    """A configuration drawn uniformly within the limits (nq).

    One-DoF joints with two finite limits are drawn uniformly between them (rad or
    m); every other entry (a floating base, continuous joints, unlimited joints)
    keeps its value in ``q_ref`` (default the robot's ``q0``). With ``spread < 1``
    the box of limits is first shrunk toward ``q_ref`` by that factor
    (``q_ref + spread (u − q_ref)``, u uniform in the limits): draws stay near ``q_ref``,
    e.g. for a humanoid whose feet must stay put. A coupled mimic joint
    (``robot.couplings``) is put where its primary's draw puts it.
    """
    if not 0.0 < spread <= 1.0:
        raise InvalidInputError(f"spread must be in (0, 1], got {spread!r}")
    q = np.array(robot.q0 if q_ref is None else q_ref, dtype=float)
    joints = bounded_joints(robot)
    return from_uniform(robot, rng.random(joints[0].size), q, spread, joints)


def from_uniform(
    robot: Robot,
    r: np.ndarray,
    q: np.ndarray,
    spread: float = 1.0,
    joints: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """:func:`sample_configuration` from its uniform numbers ``r`` in [0, 1) (one per
    bounded joint), around ``q`` (nq, written to); ``joints``: the robot's
    :func:`bounded_joints`, if at hand."""
    iq, lo, hi = bounded_joints(robot) if joints is None else joints
    # rng.uniform(lo, hi), without its broadcasting checks: the same numbers (it computes
    # lo + (hi - lo) * next_double; tests/test_ik_kernel.py holds the two equal).
    u = lo + (hi - lo) * r
    q[iq] = u if spread == 1.0 else q[iq] + spread * (u - q[iq])
    # Coupled mimic joints follow their primary's draw (their hard rows hold them there).
    return robot.couple(q)
