"""URDF ``<mimic>`` joints: the tags, the limits they put on the joint they follow, and v's map.

A mimicking joint follows another one (its *primary*) as
``q_mimic = multiplier · q_primary + offset`` (rad or m). A robot reads them in
one of two ways (:meth:`taskqp.Robot.from_urdf` with ``mimic=True``):

- ``"pinocchio"``: Pinocchio ≥ 3.4 builds a ``JointModelMimic`` that has no
  entry of its own in ``q`` or ``v`` (the Panda's fingers: nq 9 → 8); its
  kinematics follow the primary.
- ``"coupling"``: the mimicking joint stays a joint of its own, and every
  solve holds ``q_mimic − multiplier · q_primary = offset`` as a hard
  :class:`~taskqp.JointCouplingTask` (the problem layout adds them). Used where
  Pinocchio cannot read the tags (before 3.4, or URDFs it refuses).

Either way the mimicking joint's own position and velocity limits are folded
into the primary's entries of the model's limit arrays
(:func:`fold_limits`), so every limit, cost and sampler that reads the model
bounds the primary by them without knowing about mimic joints.
"""

from __future__ import annotations

import difflib
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass, replace

import numpy as np
import pinocchio as pin

from .exceptions import MimicError

#: Pinocchio's "no limit" is ±max double; beyond this a bound counts as none (as in _joints).
UNLIMITED = 1e10
#: The first Pinocchio release whose URDF parser builds ``JointModelMimic`` (``mimic=True``).
PINOCCHIO_MIMIC = (3, 4)
#: URDF joint types a mimic tag may sit on (one q and one v entry in both paths).
_ONE_DOF = ("revolute", "prismatic")


@dataclass(frozen=True)
class MimicJoint:
    """One ``<mimic>`` tag: ``q[joint] = multiplier · q[primary] + offset``.

    Attributes:
        joint: The mimicking joint.
        primary: The joint it follows (after resolving the name the tag writes).
        multiplier: Unitless (m/m or rad/rad).
        offset: In the mimicking joint's unit (rad or m).
        lower, upper: The mimicking joint's own position limits (±inf if none).
        velocity: Its own velocity limit (inf if none; the URDF's 0 reads as none).
        written: The primary's name as the tag writes it.
    """

    joint: str
    primary: str
    multiplier: float = 1.0
    offset: float = 0.0
    lower: float = -np.inf
    upper: float = np.inf
    velocity: float = np.inf
    written: str = ""

    def follow(self, q_primary: float) -> float:
        """The mimicking joint's position for the primary's ``q_primary`` (rad or m)."""
        return self.multiplier * q_primary + self.offset

    def primary_range(self) -> tuple[float, float]:
        """The primary positions that keep this joint inside ``[lower, upper]``."""
        s, o = self.multiplier, self.offset
        if s == 0.0:
            return -np.inf, np.inf
        a, b = (self.lower - o) / s, (self.upper - o) / s
        return (a, b) if s > 0 else (b, a)

    def primary_speed(self) -> float:
        """The primary speed that keeps this joint inside its velocity limit (inf if none)."""
        if self.multiplier == 0.0:
            return np.inf
        return self.velocity / abs(self.multiplier)


def pinocchio_reads_mimic(version: str | None = None) -> bool:
    """True if the installed Pinocchio (or ``version``) builds mimic joints from a URDF."""
    text = pin.__version__ if version is None else version
    parts = []
    for piece in text.split(".")[:2]:
        digits = "".join(ch for ch in piece if ch.isdigit())
        parts.append(int(digits) if digits else 0)
    return tuple(parts) >= PINOCCHIO_MIMIC


def mimic_support() -> str:
    """One sentence: how ``mimic=True`` reads mimic joints with the installed Pinocchio."""
    if pinocchio_reads_mimic():
        return (
            f"Pinocchio {pin.__version__} builds them as JointModelMimic (no q/v entry of "
            "their own); URDFs it refuses are read as hard JointCouplingTasks"
        )
    return (
        f"Pinocchio {pin.__version__} (< {'.'.join(map(str, PINOCCHIO_MIMIC))}) does not "
        "read them: each is a joint of its own, held by a hard JointCouplingTask"
    )


def _number(element: ET.Element, name: str, default: float, where: str) -> float:
    text = element.get(name)
    if text is None:
        return default
    try:
        value = float(text)
    except ValueError as exc:
        raise MimicError(f"{where}: {name}={text!r} is not a number") from exc
    if not np.isfinite(value):
        raise MimicError(f"{where}: {name}={text!r} must be finite")
    return value


def _limit(element: ET.Element, name: str, default: float) -> float:
    text = element.get(name)
    try:
        return default if text is None else float(text)
    except ValueError:
        return default  # a malformed limit is the URDF parser's to report, not ours


def _shared_prefix(a: str, b: str) -> int:
    """How many leading characters two joint names share."""
    n = 0
    for x, y in zip(a, b, strict=False):
        if x != y:
            break
        n += 1
    return n


def _resolve(written: str, joint: str, names: list[str], where: str) -> str:
    """The joint a tag names: itself if it exists, else the one unique best suffix match.

    Some URDFs name the primary without the side prefix both hands share
    (``index_q1`` for ``Left_index_q1`` and ``Right_index_q1``); the one that
    shares the longest prefix with the mimicking joint is meant.
    """
    if written in names:
        return written
    ends = [n for n in names if n.endswith(written) and n != joint]
    if ends:
        shared = [_shared_prefix(n, joint) for n in ends]
        best = max(shared)
        winners = [n for n, k in zip(ends, shared, strict=True) if k == best]
        if len(winners) == 1:
            return winners[0]
        raise MimicError(
            f"{where}: joint={written!r} is not a joint of the URDF, and several joints end "
            f"with it ({', '.join(repr(w) for w in winners)}); name the primary joint in full"
        )
    near = difflib.get_close_matches(written, names, n=3, cutoff=0.3)
    raise MimicError(
        f"{where}: joint={written!r} is not a joint of the URDF"
        + (f"; nearest: {', '.join(repr(n) for n in near)}" if near else "")
    )


def read_mimic_tags(path: str | os.PathLike[str]) -> tuple[MimicJoint, ...]:
    """Every ``<mimic>`` tag of a URDF, its primary resolved and chains composed.

    A tag on a fixed joint is skipped (the joint does not move). A mimicking
    joint that follows another mimicking joint is rewritten to follow the
    first primary (multipliers multiply, offsets compose).

    Raises:
        MimicError: the file has no ``<mimic>`` tag on a moving joint, a tag
            lacks ``joint=``, has a multiplier or offset that is not a number,
            names a joint the URDF does not have (nearest names listed), sits on
            or names a joint that is not revolute or prismatic, or the tags
            form a loop.
    """
    try:
        root = ET.parse(str(path)).getroot()
    except ET.ParseError as exc:
        raise MimicError(f"URDF {str(path)!r} is not valid XML ({exc})") from exc
    joints = {str(j.get("name")): j for j in root.findall("joint")}
    names = list(joints)
    found: dict[str, MimicJoint] = {}
    for name, element in joints.items():
        tag = element.find("mimic")
        kind = element.get("type", "")
        if tag is None or kind == "fixed":
            continue
        where = f"URDF {os.path.basename(str(path))!r}, <mimic> of joint {name!r}"
        written = tag.get("joint")
        if not written:
            raise MimicError(f"{where} has no joint= attribute (the joint it follows)")
        if kind not in _ONE_DOF:
            raise MimicError(
                f"{where}: a {kind!r} joint cannot mimic; mimic joints must be revolute or "
                "prismatic"
            )
        primary = _resolve(written, name, names, where)
        primary_kind = joints[primary].get("type", "")
        if primary == name:
            raise MimicError(f"{where} names the joint itself")
        if primary_kind not in _ONE_DOF:
            raise MimicError(
                f"{where}: it follows {primary!r}, a {primary_kind!r} joint; the joint "
                "followed must be revolute or prismatic"
            )
        limit = element.find("limit")
        lower = upper = velocity = None
        if limit is not None:
            lower = _limit(limit, "lower", -np.inf)
            upper = _limit(limit, "upper", np.inf)
            velocity = _limit(limit, "velocity", np.inf)
        found[name] = MimicJoint(
            name,
            primary,
            _number(tag, "multiplier", 1.0, where),
            _number(tag, "offset", 0.0, where),
            -np.inf if lower is None else lower,
            np.inf if upper is None else upper,
            np.inf if velocity is None or velocity <= 0.0 else velocity,
            written,
        )
    if not found:
        raise MimicError(
            f"URDF {str(path)!r} has no <mimic> tag on a moving joint; load it with "
            "mimic=False (the default)"
        )
    return tuple(_compose(found[n], found) for n in found)


def _compose(m: MimicJoint, found: dict[str, MimicJoint]) -> MimicJoint:
    """``m`` rewritten to follow a joint that mimics nothing."""
    seen = {m.joint}
    while m.primary in found:
        if m.primary in seen:
            raise MimicError(f"the <mimic> tags of joints {sorted(seen)} form a loop")
        seen.add(m.primary)
        up = found[m.primary]
        m = replace(
            m,
            primary=up.primary,
            multiplier=m.multiplier * up.multiplier,
            offset=m.multiplier * up.offset + m.offset,
        )
    return m


def model_mimic_joints(model: pin.Model) -> tuple[MimicJoint, ...]:
    """The ``JointModelMimic`` joints of a Pinocchio model (limits unknown: ±inf)."""
    out = []
    for jid in getattr(model, "mimicking_joints", ()):
        joint = model.joints[int(jid)].extract()
        primary = _primary_id(model, int(jid))
        out.append(
            MimicJoint(
                str(model.names[int(jid)]),
                str(model.names[primary]),
                float(joint.scaling),
                float(joint.offset),
            )
        )
    return tuple(out)


def _primary_id(model: pin.Model, jid: int) -> int:
    """The joint a Pinocchio mimic joint follows (mimicking_joints and mimicked_joints pair up)."""
    mimicking = [int(j) for j in model.mimicking_joints]
    return int(model.mimicked_joints[mimicking.index(jid)])


def fold_limits(model: pin.Model, mimics: tuple[MimicJoint, ...]) -> None:
    """Tighten each primary's limits in ``model`` by its mimicking joints' own limits.

    ``q_primary`` is kept where every mimicking joint stays inside
    ``[lower, upper]`` (a negative multiplier swaps the sides), and
    ``|v_primary| ≤ velocity / |multiplier|``. Writing them into the model's
    arrays (rather than into one limit class) means every reader of the
    model's limits (position and velocity limits, the joint-limit cost, IK's
    sampler, the out-of-range report) bounds the primary the same way.

    Raises:
        MimicError: no primary position keeps a mimicking joint inside its limits.
    """
    lower = np.array(model.lowerPositionLimit, dtype=float)
    upper = np.array(model.upperPositionLimit, dtype=float)
    speed = np.array(model.velocityLimit, dtype=float)
    for m in mimics:
        joint = model.joints[model.getJointId(m.primary)]
        iq, iv = joint.idx_q, joint.idx_v
        lo, hi = m.primary_range()
        new_lo, new_hi = max(lower[iq], lo), min(upper[iq], hi)
        if new_lo > new_hi:
            raise MimicError(
                f"mimic joint {m.joint!r} (= {m.multiplier:g} · {m.primary!r} + {m.offset:g}) "
                f"cannot stay inside its limits [{m.lower:g}, {m.upper:g}] for any position of "
                f"{m.primary!r} in [{lower[iq]:g}, {upper[iq]:g}]; fix the URDF's limits or tag"
            )
        if np.isfinite(new_lo) or lower[iq] > -UNLIMITED:
            lower[iq] = new_lo
        if np.isfinite(new_hi) or upper[iq] < UNLIMITED:
            upper[iq] = new_hi
        cap = m.primary_speed()
        if np.isfinite(cap) and (speed[iv] <= 0.0 or cap < speed[iv]):
            speed[iv] = cap
    model.lowerPositionLimit = lower
    model.upperPositionLimit = upper
    model.velocityLimit = speed
    _fold_velocity_sides(model, speed)


def _fold_velocity_sides(model: pin.Model, speed: np.ndarray) -> None:
    """Pinocchio ≥ 4 also keeps each side of the velocity limit; tighten them alike.

    Its URDF parser writes both sides as the URDF's (positive) velocity, and
    its reductions check that they stay ordered, so both take the new limit.
    """
    if not hasattr(model, "upperVelocityLimit"):
        return
    upper = np.minimum(np.array(model.upperVelocityLimit, dtype=float), speed)
    lower = np.array(model.lowerVelocityLimit, dtype=float)
    positive = lower >= 0  # the parser's convention: a magnitude
    lower[positive] = np.minimum(lower[positive], speed[positive])
    lower[~positive] = np.maximum(lower[~positive], -speed[~positive])
    model.upperVelocityLimit = upper
    model.lowerVelocityLimit = lower


def tangent_map(model: pin.Model) -> np.ndarray | None:
    """``G`` (nvExtended x nv) with ``v_extended = G v``, or None for a model without mimic joints.

    Pinocchio ≥ 3.4 keeps one column per joint in ``data.J`` (``nvExtended``
    columns), a mimic joint's included; the tasks' rows take one column per
    entry of ``v``. ``data.J @ G`` adds each mimic column, times its
    multiplier, into its primary's.
    """
    n_ext = int(getattr(model, "nvExtended", model.nv))
    if n_ext == model.nv and not len(getattr(model, "mimicking_joints", ())):
        return None
    G = np.zeros((n_ext, model.nv))
    mimicking = {int(j) for j in model.mimicking_joints}
    for jid in range(1, model.njoints):
        joint = model.joints[jid]
        col = int(joint.idx_vExtended)
        if jid in mimicking:
            primary = model.joints[_primary_id(model, jid)]
            scale = float(joint.extract().scaling)
            for k in range(primary.nv):
                G[col + k, primary.idx_v + k] = scale
        else:
            for k in range(joint.nv):
                G[col + k, joint.idx_v + k] = 1.0
    return G
