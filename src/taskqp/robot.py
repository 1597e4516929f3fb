"""Robot models: URDF files, example-robot-data, a ``pin.Model``, or a planar chain built in code.

Only kinematics are loaded up front; the collision geometry (meshes) is read
on first use of :attr:`Robot.collision_model`. Models from the
``example-robot-data`` package are found in its installed data folder and loaded
with Pinocchio directly: the package's separate Python loader pins an old data
release, and reading URDF + SRDF ourselves keeps the dependency to the data alone.
"""

from __future__ import annotations

import difflib
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

import numpy as np
import pinocchio as pin

from .collision.geometry import load_collision_model
from .exceptions import (
    JointNotFoundError,
    MimicError,
    RobotNotFoundError,
    ShapeError,
    UnsupportedError,
    WrongTypeError,
)
from .mimic import (
    MimicJoint,
    fold_limits,
    model_mimic_joints,
    pinocchio_reads_mimic,
    read_mimic_tags,
)
from .planar_chain import planar_chain


@dataclass(frozen=True)
class ExampleRobot:
    """Where an example-robot-data model lives and how to load it."""

    urdf: str
    srdf: str | None = None
    floating_base: bool = False
    reference: str | None = None
    locked_joints: tuple[str, ...] = ()


#: Models of the ``example-robot-data`` package that :meth:`Robot.from_example` knows.
EXAMPLE_ROBOTS: dict[str, ExampleRobot] = {
    "talos": ExampleRobot(
        "talos_data/robots/talos_reduced.urdf", "talos_data/srdf/talos.srdf", True, "half_sitting"
    ),
    "talos_full": ExampleRobot(
        "talos_data/robots/talos_full_v2.urdf", "talos_data/srdf/talos.srdf", True, "half_sitting"
    ),
    "panda": ExampleRobot(
        "panda_description/urdf/panda.urdf",
        "panda_description/srdf/panda.srdf",
        False,
        "default",
        ("panda_finger_joint1", "panda_finger_joint2"),
    ),
    "panda_with_fingers": ExampleRobot(
        "panda_description/urdf/panda.urdf", "panda_description/srdf/panda.srdf", False, "default"
    ),
    "ur5": ExampleRobot("ur_description/urdf/ur5_robot.urdf", "ur_description/srdf/ur5.srdf"),
    "ur3": ExampleRobot("ur_description/urdf/ur3_robot.urdf"),
    "ur10": ExampleRobot("ur_description/urdf/ur10_robot.urdf"),
    "kinova": ExampleRobot(
        "kinova_description/robots/kinova.urdf", "kinova_description/srdf/kinova.srdf"
    ),
    "g1": ExampleRobot("g1_description/urdf/g1_29dof_rev_1_0.urdf", None, True),
    "go1": ExampleRobot(
        "go1_description/urdf/go1.urdf", "go1_description/srdf/go1.srdf", True, "standing"
    ),
    "go2": ExampleRobot(
        "go2_description/urdf/go2.urdf", "go2_description/srdf/go2.srdf", True, "standing"
    ),
    "solo12": ExampleRobot(
        "solo_description/robots/solo12.urdf", "solo_description/srdf/solo.srdf", True, "standing"
    ),
    "anymal": ExampleRobot(
        "anymal_c_simple_description/urdf/anymal.urdf",
        "anymal_c_simple_description/srdf/anymal.srdf",
        True,
        "standing",
    ),
    "tiago": ExampleRobot("tiago_description/robots/tiago_no_hand.urdf"),
}


def example_robot_data_dir() -> Path:
    """Folder holding example-robot-data's ``robots/`` tree.

    The ``EXAMPLE_ROBOT_DATA_DIR`` environment variable overrides the search.

    Raises:
        RobotNotFoundError: the package is not installed.
    """
    env = os.environ.get("EXAMPLE_ROBOT_DATA_DIR")
    if env:
        return Path(env)
    try:
        dist = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError as exc:
        raise RobotNotFoundError(
            "the example-robot-data package is not installed; `pip install example-robot-data`"
        ) from exc
    for rel in ("cmeel.prefix/share/example-robot-data/robots",):
        path = Path(str(dist.locate_file(rel)))
        if path.is_dir():
            return path
    raise RobotNotFoundError(
        "example-robot-data is installed but its robots/ folder was not found; "
        "set EXAMPLE_ROBOT_DATA_DIR to the folder that holds talos_data/, panda_description/ ..."
    )


def _near(name: str, names: Iterable[str], n: int = 5) -> str:
    names = list(names)
    near = difflib.get_close_matches(name, names, n=n, cutoff=0.3)
    if not near:
        near = names[:n]
    return ", ".join(repr(x) for x in near)


#: How many URDF files a "this is a folder" message lists.
_LISTED = 8


def _directory_message(path: Path) -> str:
    """Why a folder is not a URDF file, and the URDF files it holds.

    Looks two folders deep (a package's ``urdf/`` folder, example-robot-data's
    ``robots/<robot>/urdf/``), not further: the folder may be a large tree.
    """
    patterns = ("*.urdf", "*/*.urdf", "*/*/*.urdf")
    found = sorted(p for pattern in patterns for p in path.glob(pattern) if p.is_file())
    if not found:
        return (
            f"{str(path)!r} is a directory, not a URDF file, and holds no .urdf file; "
            "pass the path of the robot's .urdf file"
        )
    shown = ", ".join(str(p.relative_to(path)) for p in found[:_LISTED])
    more = f" and {len(found) - _LISTED} more" if len(found) > _LISTED else ""
    return (
        f"{str(path)!r} is a directory, not a URDF file; pass one of the .urdf files it "
        f"holds: {shown}{more} (e.g. Robot.from_urdf({str(found[0])!r}))"
    )


def _build_urdf(path: Path, floating_base: bool, mimic: bool) -> pin.Model:
    args: list[object] = [str(path)]
    if floating_base:
        args.append(pin.JointModelFreeFlyer())
    if mimic:
        return pin.buildModelFromUrdf(*args, mimic=True)
    return pin.buildModelFromUrdf(*args)


#: The model's limit arrays a pickled recipe restores.
_LIMIT_ARRAYS = (
    "lowerPositionLimit",
    "upperPositionLimit",
    "velocityLimit",
    "lowerVelocityLimit",
    "upperVelocityLimit",
    "effortLimit",
)


@dataclass(frozen=True)
class _Recipe:
    """A URDF model built with mimic joints, then reduced by each lock in turn."""

    urdf: str
    floating_base: bool
    mimic: bool | str
    locks: tuple[tuple[tuple[str, ...], tuple[float, ...]], ...] = ()

    def build(self) -> pin.Model:
        path = Path(self.urdf)
        model = _build_model(path, self.floating_base, read_mimic_tags(path), self.mimic)[0]
        for names, q_ref in self.locks:
            ids = [int(model.getJointId(n)) for n in names]
            model = pin.buildReducedModel(model, ids, np.array(q_ref))
        return model

    def locked(self, names: Sequence[str], q_ref: np.ndarray) -> _Recipe:
        lock = (tuple(names), tuple(float(x) for x in q_ref))
        return _Recipe(self.urdf, self.floating_base, self.mimic, (*self.locks, lock))


#: What ``mimic=`` takes: off, the best path, or one path by name.
MIMIC_CHOICES = (False, True, "pinocchio", "coupling")


def _check_mimic(mimic: object) -> bool | str:
    if isinstance(mimic, (bool, np.bool_)):
        return bool(mimic)
    if isinstance(mimic, str) and mimic in MIMIC_CHOICES:
        return mimic
    raise MimicError(
        f"mimic={mimic!r}: give False (no mimic joints), True (Pinocchio's mimic joints where "
        "it can read them, else hard couplings), 'pinocchio' or 'coupling'"
    )


def _build_model(
    path: Path, floating_base: bool, mimics: tuple[MimicJoint, ...], mimic: bool | str = True
) -> tuple[pin.Model, str, str]:
    """The URDF's model, how its mimic joints are read (``mimic_mode``) and why.

    Pinocchio's mimic joints where it can build them; else the plain model,
    whose mimicking joints the solvers hold by hard couplings. The mimicking
    joints' limits are folded into their primaries' (:func:`taskqp.mimic.fold_limits`).
    """
    if not mimics:
        return _build_urdf(path, floating_base, False), "none", ""
    why = "mimic='coupling' asked for"
    if mimic != "coupling" and pinocchio_reads_mimic():
        try:
            model = _build_urdf(path, floating_base, True)
        except (ValueError, RuntimeError) as exc:  # pin refuses some URDFs' tags
            why = f"Pinocchio {pin.__version__} refuses this URDF's tags ({exc})"
            if mimic == "pinocchio":
                raise MimicError(
                    f"mimic='pinocchio': {why}; pass mimic=True to hold them by couplings"
                ) from exc
        else:
            fold_limits(model, mimics)
            return (
                model,
                "pinocchio",
                (
                    f"{len(mimics)} mimic joint(s) read by Pinocchio {pin.__version__} as "
                    "JointModelMimic"
                ),
            )
    elif mimic != "coupling":
        why = f"Pinocchio {pin.__version__} reads no mimic joints (needs >= 3.4)"
        if mimic == "pinocchio":
            raise MimicError(f"mimic='pinocchio': {why}; pass mimic=True to hold them by couplings")
    model = _build_urdf(path, floating_base, False)
    for m in mimics:
        for name in (m.joint, m.primary):
            if not model.existJointName(name):
                raise MimicError(
                    f"<mimic> of joint {m.joint!r} names {name!r}, which the model built from "
                    f"{str(path)!r} does not have"
                )
    fold_limits(model, mimics)
    renamed = [f"{m.written!r} read as {m.primary!r}" for m in mimics if m.written != m.primary]
    return (
        model,
        "coupling",
        (
            f"{len(mimics)} mimic joint(s) held by hard JointCouplingTasks: {why}"
            + (f"; {', '.join(sorted(set(renamed)))}" if renamed else "")
        ),
    )


def _mimic_groups(mimics: Sequence[MimicJoint], names: Sequence[str]) -> list[str]:
    """``names`` with every joint of a mimic group one of them belongs to."""
    out = list(names)
    touched = set(names)
    for m in mimics:
        if m.joint in touched or m.primary in touched:
            touched.add(m.primary)
    for m in mimics:
        if m.primary in touched:
            for name in (m.primary, m.joint):
                if name not in out:
                    out.append(name)
    return out


@dataclass(frozen=True)
class CollisionSource:
    """Where a robot's collision geometry is read from when first needed."""

    urdf: str
    package_dirs: tuple[str, ...] = ()
    srdf: str | None = None


class Robot:
    """A Pinocchio model with its reference posture (and, on demand, its collision geometry).

    Args:
        model: Kinematic model.
        q0: Reference configuration (size nq). Defaults to the model's neutral one.
        name: Label used in messages and plots.
        collision_model: Collision geometry (``pin.GeometryModel`` with its
            self-collision pairs), for a model not loaded from a URDF; robots
            loaded with :meth:`from_urdf` read theirs on first use.
    """

    def __init__(
        self,
        model: pin.Model,
        q0: np.ndarray | None = None,
        name: str = "",
        collision_model: pin.GeometryModel | None = None,
    ) -> None:
        if not isinstance(model, pin.Model):
            raise WrongTypeError(
                f"Robot expects a pinocchio.Model, got {type(model).__name__}; for a file or a "
                "name use Robot.from_urdf(path) or Robot.from_example(name)"
            )
        self.model = model
        self.name = name or model.name
        if q0 is None:
            q0 = pin.neutral(model)
        q0 = np.asarray(q0, dtype=float).reshape(-1)
        if q0.size != model.nq:
            raise ShapeError(f"q0 of robot {self.name!r} must have nq={model.nq} entries")
        self.q0 = q0
        #: The mimic joints (URDF ``<mimic>`` tags, or the model's ``JointModelMimic``).
        self.mimic_joints: tuple[MimicJoint, ...] = model_mimic_joints(model)
        #: How they are read: "pinocchio" (JointModelMimic), "coupling" (joints of their
        #: own held by hard couplings) or "none".
        self.mimic_mode = "pinocchio" if self.mimic_joints else "none"
        #: Why that mode, in words.
        self.mimic_note = (
            f"{len(self.mimic_joints)} Pinocchio mimic joint(s)" if self.mimic_joints else ""
        )
        #: How to build the model again (URDF, options, joint locks), for pickling a
        #: model with Pinocchio mimic joints (see __getstate__); None otherwise.
        self._recipe: _Recipe | None = None
        self._collision_model: pin.GeometryModel | None = None
        self.collision_source: CollisionSource | None = None
        if collision_model is not None:
            self.set_collision_model(collision_model)

    # ------------------------------------------------------------ collision
    @property
    def has_collision_geometry(self) -> bool:
        """True if :attr:`collision_model` can be given (set, or readable from a URDF)."""
        return self._collision_model is not None or self.collision_source is not None

    @property
    def collision_model(self) -> pin.GeometryModel:
        """Collision geometry with its self-collision pairs, loaded on first use.

        Meshes as the URDF gives them; pairs disabled by the SRDF, and pairs that
        cannot move apart, are removed (:mod:`taskqp.collision.geometry`).

        Raises:
            UnsupportedError: the robot was built in code without collision geometry.
            RobotNotFoundError: a mesh file could not be found.
        """
        if self._collision_model is None:
            src = self.collision_source
            if src is None:
                raise UnsupportedError(
                    f"robot {self.name!r} has no collision geometry: load it with "
                    "Robot.from_urdf / from_example, or pass a pin.GeometryModel to "
                    "robot.set_collision_model(...)"
                )
            self._collision_model = load_collision_model(
                self.model, src.urdf, src.package_dirs, src.srdf
            )
        return self._collision_model

    def set_collision_model(self, collision_model: pin.GeometryModel) -> None:
        """Use ``collision_model`` (geometries on this robot's joints, with their pairs)."""
        if not isinstance(collision_model, pin.GeometryModel):
            raise WrongTypeError(
                f"collision_model of robot {self.name!r} must be a pin.GeometryModel, got "
                f"{type(collision_model).__name__}"
            )
        for obj in collision_model.geometryObjects:
            if obj.parentJoint >= self.model.njoints:
                raise ShapeError(
                    f"geometry {obj.name!r} hangs on joint {obj.parentJoint}, but robot "
                    f"{self.name!r} has {self.model.njoints} joints"
                )
        self._collision_model = collision_model

    # ----------------------------------------------------------------- mimic
    @property
    def couplings(self) -> tuple[MimicJoint, ...]:
        """Mimic joints held by hard couplings (``mimic_mode == "coupling"``), else ``()``.

        Every :class:`~taskqp.Solver` (and :func:`~taskqp.solve`, IK) on this robot
        adds ``q[joint] − multiplier · q[primary] = offset`` as a hard
        :class:`~taskqp.JointCouplingTask`: its problem layout appends them to the
        constraints (``taskqp.problem.couplings``).
        """
        return self.mimic_joints if self.mimic_mode == "coupling" else ()

    def couple(self, q: np.ndarray) -> np.ndarray:
        """``q`` (nq) with every coupled mimicking joint moved onto its primary's relation.

        The identity for Pinocchio mimic joints (they have no entry of their own).
        """
        q = np.array(q, dtype=float)
        for m in self.couplings:
            q[self.model.joints[self.joint_id(m.joint)].idx_q] = m.follow(
                float(q[self.model.joints[self.joint_id(m.primary)].idx_q])
            )
        return q

    def coupling_error(self, q: np.ndarray) -> tuple[float, str]:
        """``(largest |q[joint] − (multiplier q[primary] + offset)|, that joint)`` over the
        couplings (rad or m; ``(0.0, "")`` without couplings)."""
        worst, name = 0.0, ""
        for m in self.couplings:
            qj = float(q[self.model.joints[self.joint_id(m.joint)].idx_q])
            qp = float(q[self.model.joints[self.joint_id(m.primary)].idx_q])
            off = abs(qj - m.follow(qp))
            if off > worst:
                worst, name = off, m.joint
        return worst, name

    def _set_mimic(self, mimics: tuple[MimicJoint, ...], mode: str, note: str) -> None:
        self.mimic_joints, self.mimic_mode, self.mimic_note = mimics, mode, note

    # ------------------------------------------------------------- pickling
    def __getstate__(self) -> dict[str, object]:
        """The robot's state; a model with Pinocchio mimic joints travels as its recipe.

        Pinocchio 4.1 unpickles a ``JointModelMimic`` into a model whose forward
        kinematics crash the process, so such a model is built again from its
        URDF (and joint locks) on unpickling, its limit arrays restored.
        """
        state = self.__dict__.copy()
        if len(getattr(self.model, "mimicking_joints", ())):
            if self._recipe is None:
                raise UnsupportedError(
                    f"robot {self.name!r} has Pinocchio mimic joints in a model given in code, "
                    f"which Pinocchio {pin.__version__} cannot copy or pickle intact (its "
                    "kinematics crash once unpickled); load it with Robot.from_urdf(..., "
                    "mimic=True), which pickles as its URDF, or use mimic='coupling'"
                )
            model = self.model
            state["model"] = None
            state["_limit_arrays"] = {
                name: np.array(getattr(model, name))
                for name in _LIMIT_ARRAYS
                if hasattr(model, name)
            }
        return state

    def __setstate__(self, state: dict[str, object]) -> None:
        arrays = state.pop("_limit_arrays", None)
        self.__dict__.update(state)
        if self.model is None and self._recipe is not None:
            self.model = self._recipe.build()
            for name, values in (arrays or {}).items():  # type: ignore[attr-defined]
                setattr(self.model, name, values)

    # ---------------------------------------------------------------- loaders
    @classmethod
    def from_urdf(
        cls,
        path: str | os.PathLike[str],
        floating_base: bool = False,
        package_dirs: Sequence[str] | None = None,
        srdf: str | os.PathLike[str] | None = None,
        reference: str | None = None,
        locked_joints: Sequence[str] = (),
        mimic: bool | str = False,
    ) -> Robot:
        """Load a URDF (kinematics only).

        Args:
            path: URDF file (a folder is refused, with the .urdf files it holds listed).
            floating_base: Add a free-flyer root joint (nq += 7, nv += 6).
            package_dirs: Folders holding the packages named by ``package://``
                mesh URIs; only read when the collision geometry is first used
                (default: the URDF's folder and its parents).
            srdf: Optional SRDF whose ``group_state`` gives the reference posture
                and whose ``disable_collisions`` entries prune the self-collision pairs.
            reference: Name of the SRDF ``group_state`` to use as ``q0``.
            locked_joints: Joints to lock at ``q0`` (e.g. fingers). Locking one joint
                of a mimic group (a primary and the joints that mimic it) locks the group.
            mimic: Read the URDF's ``<mimic>`` tags: as Pinocchio mimic joints where
                the installed Pinocchio can (≥ 3.4, and a URDF it accepts), else as
                joints of their own held by hard couplings. ``robot.mimic_mode``
                says which (``"pinocchio"`` or ``"coupling"``), ``robot.mimic_note``
                why. Either way each mimicking joint's own limits also bound its
                primary (:mod:`taskqp.mimic`). ``"pinocchio"`` or ``"coupling"``
                asks for one path (``"pinocchio"`` raises where Pinocchio cannot).

        Raises:
            MimicError: ``mimic`` is set and the URDF has no ``<mimic>`` tag, or a bad
                one; ``mimic="pinocchio"`` where Pinocchio cannot read them; or
                ``mimic`` is not one of False, True, "pinocchio", "coupling".
        """
        path = Path(path)
        if path.is_dir():
            raise RobotNotFoundError(_directory_message(path))
        if not path.is_file():
            raise RobotNotFoundError(f"URDF file {str(path)!r} does not exist")
        mimic = _check_mimic(mimic)
        mimics: tuple[MimicJoint, ...] = read_mimic_tags(path) if mimic else ()
        model, mode, note = _build_model(path, floating_base, mimics, mimic)
        q0 = pin.neutral(model)
        if srdf is not None:
            pin.loadReferenceConfigurations(model, str(srdf), False)
            if reference is not None:
                if reference not in model.referenceConfigurations:
                    known = [item.key() for item in model.referenceConfigurations]
                    raise RobotNotFoundError(
                        f"SRDF {str(srdf)!r} has no group_state {reference!r}; known: {known}"
                    )
                q0 = np.array(model.referenceConfigurations[reference], dtype=float)
        robot = cls(model, q0, name=path.stem)
        if mimics:
            robot._set_mimic(mimics, mode, note)
            robot.q0 = robot.couple(robot.q0)
            if mode == "pinocchio":
                robot._recipe = _Recipe(str(path), bool(floating_base), mimic)
        dirs = (
            tuple(str(d) for d in package_dirs)
            if package_dirs is not None
            else tuple(str(d) for d in path.resolve().parents)
        )
        robot.collision_source = CollisionSource(
            str(path), dirs, None if srdf is None else str(srdf)
        )
        if locked_joints:
            robot = robot.lock_joints(locked_joints)
        return robot

    @classmethod
    def from_example(
        cls,
        name: str,
        floating_base: bool | None = None,
        locked_joints: Sequence[str] | None = None,
        mimic: bool | str = False,
    ) -> Robot:
        """Load a model shipped by the ``example-robot-data`` package (offline).

        Args:
            name: One of :data:`EXAMPLE_ROBOTS` (``talos``, ``panda``, ``ur5``, ``g1``, ``go1``...).
            floating_base: Override the model's default (humanoids and quadrupeds float).
            locked_joints: Override the joints locked by default (Panda's fingers).
            mimic: Read the URDF's ``<mimic>`` tags (see :meth:`from_urdf`);
                ``"panda_with_fingers"`` is the Panda with its mimic fingers free.
        """
        key = name.lower()
        if key not in EXAMPLE_ROBOTS:
            raise RobotNotFoundError(
                f"unknown example robot {name!r}; did you mean {_near(key, EXAMPLE_ROBOTS)}? "
                f"Known: {sorted(EXAMPLE_ROBOTS)}"
            )
        spec = EXAMPLE_ROBOTS[key]
        root = example_robot_data_dir()
        urdf = root / spec.urdf
        if not urdf.is_file():
            raise RobotNotFoundError(
                f"example robot {name!r}: {spec.urdf} is not in {root}; "
                "upgrade example-robot-data or load the URDF with Robot.from_urdf"
            )
        robot = cls.from_urdf(
            urdf,
            floating_base=spec.floating_base if floating_base is None else floating_base,
            # The URDFs name meshes package://example-robot-data/robots/...: the
            # package folder "example-robot-data" sits two levels above robots/.
            package_dirs=[str(root.parent.parent)],
            srdf=root / spec.srdf if spec.srdf else None,
            reference=spec.reference,
            locked_joints=spec.locked_joints if locked_joints is None else locked_joints,
            mimic=mimic,
        )
        robot.name = key
        return robot

    @classmethod
    def planar(
        cls,
        n_links: int = 3,
        link_length: float | Sequence[float] = 1.0,
        q_min: float | Sequence[float] = -np.pi * 0.75,
        q_max: float | Sequence[float] = np.pi * 0.75,
        v_max: float | Sequence[float] = 2.0,
        floating_base: bool = False,
    ) -> Robot:
        """A planar chain of revolute joints about z, built in code (no files).

        Links lie along x at q = 0; the end-effector frame is ``"end_effector"``
        at the tip of the last link, and each joint has a frame ``"link{i}"``.

        Args:
            n_links: Number of links (and joints), >= 1.
            link_length: Length of each link (m), a scalar or one per link.
            q_min: Lower joint limits (rad).
            q_max: Upper joint limits (rad).
            v_max: Joint velocity limits (rad/s).
            floating_base: Mount the chain on a free-flyer.
        """
        if int(n_links) < 1:
            raise ShapeError(f"a planar chain needs n_links >= 1, got {n_links}")
        n = int(n_links)
        lengths, lo, hi, vm = (
            np.broadcast_to(np.asarray(x, dtype=float), (n,))
            for x in (link_length, q_min, q_max, v_max)
        )
        model = planar_chain(lengths, lo, hi, vm, floating_base)
        return cls(model, pin.neutral(model), name=model.name)

    # ----------------------------------------------------------- reductions
    def lock_joints(self, names: Sequence[str], q_ref: np.ndarray | None = None) -> Robot:
        """Return a reduced robot with the named joints locked at ``q_ref`` (default ``q0``).

        Locking one joint of a mimic group (a primary and the joints that mimic
        it) locks the whole group, each mimicking joint where its primary puts it.
        """
        q_ref = self.q0 if q_ref is None else np.asarray(q_ref, dtype=float)
        names = _mimic_groups(self.mimic_joints, names)
        q_ref = self.couple(q_ref)
        ids = [self.joint_id(n) for n in names]
        reduced = pin.buildReducedModel(self.model, ids, q_ref)
        q0 = (
            np.concatenate(
                [
                    q_ref[
                        self.model.joints[j].idx_q : self.model.joints[j].idx_q
                        + self.model.joints[j].nq
                    ]
                    for j in range(1, self.model.njoints)
                    if j not in ids
                ]
            )
            if reduced.nq
            else np.zeros(0)
        )
        out = Robot(reduced, q0, name=self.name)
        if self._recipe is not None:
            out._recipe = self._recipe.locked(names, q_ref)
        kept = tuple(m for m in self.mimic_joints if m.joint not in names)
        if self.mimic_mode != "none":
            if kept:
                out._set_mimic(kept, self.mimic_mode, self.mimic_note)
            else:
                out._set_mimic((), "none", "every mimic joint is locked")
        if self._collision_model is not None and self.collision_source is None:
            # Geometry given in code: Pinocchio moves it onto the reduced model's joints.
            _, reduced_geom = pin.buildReducedModel(self.model, self._collision_model, ids, q_ref)
            out.set_collision_model(reduced_geom)
        out.collision_source = self.collision_source  # the URDF reloads onto the reduced model
        return out

    # --------------------------------------------------------------- lookup
    def joint_id(self, name: str) -> int:
        """Index of a joint by name; raises :class:`JointNotFoundError` listing near names."""
        if not self.model.existJointName(name):
            raise JointNotFoundError(
                f"robot {self.name!r} has no joint {name!r}; "
                f"nearest: {_near(name, list(self.model.names)[1:])}"
            )
        return int(self.model.getJointId(name))

    @property
    def nq(self) -> int:
        """Size of the configuration vector."""
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        """Size of the tangent (velocity) vector."""
        return int(self.model.nv)

    @property
    def has_floating_base(self) -> bool:
        """True when the root joint is a free-flyer."""
        return self.model.njoints > 1 and self.model.joints[1].shortname() == "JointModelFreeFlyer"

    @property
    def frame_names(self) -> list[str]:
        """Names of every frame of the model."""
        return [f.name for f in self.model.frames]

    def __repr__(self) -> str:
        mimic = f", mimic={self.mimic_mode!r}" if self.mimic_mode != "none" else ""
        return f"Robot({self.name!r}, nq={self.nq}, nv={self.nv}{mimic})"
