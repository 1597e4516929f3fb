"""The benchmark robots as URDF text, and index maps between libraries' joint layouts.

placo and MuJoCo (mink) load a robot from URDF, not from a ``pin.Model``. This
module gives them the same robot taskqp and Pink use (:func:`problems.load_robot`):

- example-robot-data models: the installed package's URDF (read offline, never
  downloaded), with ``<visual>`` and ``<collision>`` removed (no meshes needed)
  and the joints taskqp locks (Panda's fingers) turned into fixed joints at the
  locked value;
- planar chains, built in code: a URDF written from the ``pin.Model``.

:class:`LayoutMap` converts configurations and velocities between the
Pinocchio layout of :func:`problems.load_robot` (what the harness checks and
compares) and another library's model, joint by joint and by name.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from functools import cache

import numpy as np
import pinocchio as pin
from problems import load_robot

from taskqp.robot import EXAMPLE_ROBOTS, example_robot_data_dir

#: Name given to the free-flyer joint added to floating-base robots (MuJoCo's freejoint).
FREE_JOINT = "root_joint"


def _fmt(values) -> str:
    return " ".join(repr(float(x)) for x in np.ravel(values))


def _strip_geometry(root: ET.Element) -> None:
    for link in root.findall("link"):
        for tag in ("visual", "collision"):
            for child in link.findall(tag):
                link.remove(child)


def _lock(root: ET.Element, name: str, value: float) -> None:
    """Turn joint ``name`` into a fixed joint placed where it sits at ``value``."""
    joint = next((j for j in root.findall("joint") if j.get("name") == name), None)
    if joint is None:
        raise KeyError(f"URDF has no joint {name!r}")
    kind = joint.get("type")
    origin = joint.find("origin")
    if origin is None:
        origin = ET.SubElement(joint, "origin")
    xyz = np.array([float(x) for x in (origin.get("xyz") or "0 0 0").split()])
    rpy = np.array([float(x) for x in (origin.get("rpy") or "0 0 0").split()])
    axis_el = joint.find("axis")
    axis_text = axis_el.get("xyz") if axis_el is not None else "1 0 0"
    axis = np.array([float(x) for x in axis_text.split()])
    R = pin.rpy.rpyToMatrix(*rpy)
    if kind == "prismatic":
        xyz = xyz + R @ (axis * value)
    elif kind in ("revolute", "continuous"):
        R = R @ pin.exp3(axis / np.linalg.norm(axis) * value)
    elif kind != "fixed":
        raise ValueError(f"cannot lock joint {name!r} of type {kind!r}")
    origin.set("xyz", _fmt(xyz))
    origin.set("rpy", _fmt(pin.rpy.matrixToRpy(R)))
    joint.set("type", "fixed")
    for tag in ("axis", "limit", "mimic", "dynamics", "safety_controller", "calibration"):
        for child in joint.findall(tag):
            joint.remove(child)


def _inertial(parent: ET.Element, inertia: pin.Inertia) -> None:
    if inertia.mass <= 0.0:
        return
    el = ET.SubElement(parent, "inertial")
    ET.SubElement(el, "origin", xyz=_fmt(inertia.lever), rpy="0 0 0")
    ET.SubElement(el, "mass", value=repr(float(inertia.mass)))
    I = inertia.inertia
    ET.SubElement(
        el,
        "inertia",
        ixx=repr(float(I[0, 0])),
        ixy=repr(float(I[0, 1])),
        ixz=repr(float(I[0, 2])),
        iyy=repr(float(I[1, 1])),
        iyz=repr(float(I[1, 2])),
        izz=repr(float(I[2, 2])),
    )


def _origin(parent: ET.Element, placement: pin.SE3) -> None:
    rpy = pin.rpy.matrixToRpy(placement.rotation)
    ET.SubElement(parent, "origin", xyz=_fmt(placement.translation), rpy=_fmt(rpy))


def urdf_from_model(model: pin.Model, root_link: str = "base_link") -> str:
    """URDF of a fixed-base chain of 1-DoF revolute joints about a principal axis.

    Enough for the planar chains of :meth:`taskqp.Robot.planar`: each joint
    ``j`` becomes a joint of the same name and limits whose child link is named
    after the model's BODY frame on ``j`` (``link{i}``), carrying ``j``'s
    inertia; each OP_FRAME (``end_effector``) becomes a massless link on a
    fixed joint.
    """
    axes = {"JointModelRX": "1 0 0", "JointModelRY": "0 1 0", "JointModelRZ": "0 0 1"}
    link_of = {0: root_link}
    for frame in model.frames:
        if frame.type == pin.FrameType.BODY and frame.parentJoint > 0:
            link_of.setdefault(frame.parentJoint, frame.name)
    robot = ET.Element("robot", name=model.name or "robot")
    ET.SubElement(robot, "link", name=root_link)
    for jid in range(1, model.njoints):
        jm = model.joints[jid]
        if jm.shortname() not in axes:
            raise ValueError(f"urdf_from_model: unsupported joint {jm.shortname()}")
        name = link_of.get(jid, f"{model.names[jid]}_link")
        link = ET.SubElement(robot, "link", name=name)
        _inertial(link, model.inertias[jid])
        joint = ET.SubElement(robot, "joint", name=model.names[jid], type="revolute")
        _origin(joint, model.jointPlacements[jid])
        ET.SubElement(joint, "parent", link=link_of[model.parents[jid]])
        ET.SubElement(joint, "child", link=name)
        ET.SubElement(joint, "axis", xyz=axes[jm.shortname()])
        i = jm.idx_q
        ET.SubElement(
            joint,
            "limit",
            lower=repr(float(model.lowerPositionLimit[i])),
            upper=repr(float(model.upperPositionLimit[i])),
            velocity=repr(float(model.velocityLimit[jm.idx_v])),
            effort=repr(float(model.effortLimit[jm.idx_v])),
        )
        link_of[jid] = name
    for frame in model.frames:
        if frame.type != pin.FrameType.OP_FRAME:
            continue
        ET.SubElement(robot, "link", name=frame.name)
        joint = ET.SubElement(robot, "joint", name=f"{frame.name}_fixed", type="fixed")
        _origin(joint, frame.placement)
        ET.SubElement(joint, "parent", link=link_of[frame.parentJoint])
        ET.SubElement(joint, "child", link=frame.name)
    return ET.tostring(robot, encoding="unicode")


@dataclass(frozen=True)
class RobotText:
    """A benchmark robot as URDF text, with what the other libraries must know."""

    key: str
    urdf: str
    floating_base: bool


@cache
def robot_urdf(key: str) -> RobotText:
    """URDF text of :func:`problems.load_robot` ``(key)`` (no meshes, locked joints fixed)."""
    robot = load_robot(key)
    if key.startswith("planar"):
        return RobotText(key, urdf_from_model(robot.model), False)
    spec = EXAMPLE_ROBOTS[key]
    path = example_robot_data_dir() / spec.urdf
    root = ET.fromstring(path.read_text())
    _strip_geometry(root)
    if spec.locked_joints:
        full = pin.buildModelFromUrdf(str(path))
        q_ref = pin.neutral(full)
        if spec.srdf and spec.reference:
            pin.loadReferenceConfigurations(full, str(example_robot_data_dir() / spec.srdf), False)
            q_ref = np.array(full.referenceConfigurations[spec.reference])
        for name in spec.locked_joints:
            jm = full.joints[full.getJointId(name)]
            _lock(root, name, float(q_ref[jm.idx_q]))
    return RobotText(key, ET.tostring(root, encoding="unicode"), spec.floating_base)


# ------------------------------------------------------------------ layouts
class LayoutMap:
    """Joint-by-joint index map between the Pinocchio layout and another model's.

    ``other_q`` / ``other_v``: for every 1-DoF joint of the Pinocchio model, its
    index in the other library's ``q`` and ``v`` (found by joint name). The
    free-flyer, if any, is described by ``free_q`` / ``free_v`` (first index in
    the other layout) and ``quat_wxyz`` (MuJoCo stores ``w x y z`` and the
    linear velocity in the world frame; Pinocchio ``x y z w`` and the local
    frame).
    """

    def __init__(
        self,
        model: pin.Model,
        q_index: dict[str, int],
        v_index: dict[str, int],
        nq_other: int,
        nv_other: int,
        free: tuple[int, int] | None = None,
        quat_wxyz: bool = False,
        world_linear: bool = False,
    ) -> None:
        self.model = model
        self.nq_other, self.nv_other = nq_other, nv_other
        pin_q, pin_v, oq, ov = [], [], [], []
        self.pin_free: tuple[int, int] | None = None
        for jid in range(1, model.njoints):
            jm = model.joints[jid]
            if jm.shortname() == "JointModelFreeFlyer":
                self.pin_free = (jm.idx_q, jm.idx_v)
                continue
            if jm.nq != 1 or jm.nv != 1:
                raise ValueError(f"joint {model.names[jid]!r}: only 1-DoF joints are mapped")
            name = model.names[jid]
            pin_q.append(jm.idx_q)
            pin_v.append(jm.idx_v)
            oq.append(q_index[name])
            ov.append(v_index[name])
        self.pin_q, self.pin_v = np.array(pin_q, dtype=int), np.array(pin_v, dtype=int)
        self.other_q, self.other_v = np.array(oq, dtype=int), np.array(ov, dtype=int)
        if (self.pin_free is None) != (free is None):
            raise ValueError("floating base in one model only")
        self.free = free
        self.quat_wxyz = quat_wxyz
        self.world_linear = world_linear

    # Pinocchio quaternion x y z w <-> w x y z
    def _quat_to_other(self, quat_xyzw: np.ndarray) -> np.ndarray:
        return np.roll(quat_xyzw, 1) if self.quat_wxyz else quat_xyzw

    def _quat_to_pin(self, quat: np.ndarray) -> np.ndarray:
        return np.roll(quat, -1) if self.quat_wxyz else quat

    def _base_rotation(self, q_pin: np.ndarray) -> np.ndarray:
        i = self.pin_free[0]
        return pin.Quaternion(np.asarray(q_pin[i + 3 : i + 7])).normalized().matrix()

    def q_to_other(self, q_pin: np.ndarray, q_other: np.ndarray | None = None) -> np.ndarray:
        out = np.zeros(self.nq_other) if q_other is None else np.array(q_other, dtype=float)
        out[self.other_q] = q_pin[self.pin_q]
        if self.free is not None:
            i, k = self.pin_free[0], self.free[0]
            out[k : k + 3] = q_pin[i : i + 3]
            out[k + 3 : k + 7] = self._quat_to_other(np.asarray(q_pin[i + 3 : i + 7]))
        return out

    def q_to_pin(self, q_other: np.ndarray) -> np.ndarray:
        out = pin.neutral(self.model)
        out[self.pin_q] = q_other[self.other_q]
        if self.free is not None:
            i, k = self.pin_free[0], self.free[0]
            out[i : i + 3] = q_other[k : k + 3]
            out[i + 3 : i + 7] = self._quat_to_pin(np.asarray(q_other[k + 3 : k + 7]))
        return out

    def v_to_pin(self, v_other: np.ndarray, q_pin: np.ndarray | None = None) -> np.ndarray:
        """Velocity in the Pinocchio layout; ``q_pin``: where it applies (world-frame bases)."""
        out = np.zeros(self.model.nv)
        out[self.pin_v] = v_other[self.other_v]
        if self.free is not None:
            i, k = self.pin_free[1], self.free[1]
            lin = np.asarray(v_other[k : k + 3])
            if self.world_linear:
                lin = self._base_rotation(q_pin).T @ lin
            out[i : i + 3] = lin
            out[i + 3 : i + 6] = v_other[k + 3 : k + 6]
        return out


def pin_layout_map_for_pinocchio(model: pin.Model, other: pin.Model) -> LayoutMap:
    """Map between two Pinocchio models of one robot (e.g. placo's, which always floats)."""
    q_index, v_index = {}, {}
    free = None
    for jid in range(1, other.njoints):
        jm = other.joints[jid]
        if jm.shortname() == "JointModelFreeFlyer":
            free = (jm.idx_q, jm.idx_v)
        q_index[other.names[jid]] = jm.idx_q
        v_index[other.names[jid]] = jm.idx_v
    has_free = any(
        model.joints[j].shortname() == "JointModelFreeFlyer" for j in range(1, model.njoints)
    )
    return LayoutMap(model, q_index, v_index, other.nq, other.nv, free=free if has_free else None)
