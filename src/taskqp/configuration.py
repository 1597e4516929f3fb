"""A robot at one configuration, with its kinematics computed once per update.

Every task of a stack reads the same :class:`Configuration`, so joint Jacobians
and frame placements are computed once per control step, on first use after
each update (:attr:`Configuration.data`): a step that runs in C++ on its own
copy of the model (the one-call step) never pays for them here. The centre of
mass and its Jacobian are computed on first use too.
"""

from __future__ import annotations

import difflib
import itertools
from typing import Any, Protocol

import numpy as np
import pinocchio as pin

from ._validation import as_finite_vector, check_dt, plain
from .exceptions import (
    ConfigurationError,
    FrameNotFoundError,
    UnsupportedError,
    WrongTypeError,
)
from .mimic import tangent_map
from .robot import Robot

_QUAT_TOL = 1e-6
_STAMPS = itertools.count(1)

#: How far past a revolute joint's limit (rad) a ``q`` entry is refused: one turn. A
#: start slightly outside the limits is legitimate (ConfigurationLimit steers it
#: back); a full turn past a limit is where no joint can be, most often degrees.
TURN = 2.0 * np.pi
#: Revolute joints with one q entry (continuous joints store (cos, sin) and have no limits).
_REVOLUTE = frozenset(
    {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}
)
#: Slack (rad, half a degree) when asking whether ``np.deg2rad(q)`` is within the limits:
#: degrees written to a few digits may round just past a limit.
_DEGREE_SLACK = np.deg2rad(0.5)


def _read_only_copy(q: np.ndarray) -> np.ndarray:
    out = q.copy()
    out.setflags(write=False)
    return out


def _pink_call(q: Any, extra: tuple[Any, ...]) -> str | None:
    """The message for Pink's ``Configuration(model, data, q)``, or None."""
    if isinstance(q, pin.Data) or extra:
        return (
            "Configuration takes (robot, q), not Pink's (model, data, q): taskqp makes its "
            "own pin.Data. Write tq.Configuration(model, q) (or tq.Configuration(robot, q))"
        )
    return None


def _foreign(value: Any) -> str | None:
    """How to build a taskqp configuration from another library's, or None."""
    kind = type(value)
    if kind.__module__.split(".")[0] == "pink" and kind.__name__ == "Configuration":
        return (
            "got a pink.Configuration; build a taskqp one from its model and q: "
            "tq.Configuration(pink_configuration.model, pink_configuration.q)"
        )
    return None


class Configuration:
    """Robot model plus configuration ``q`` (size nq) and cached kinematics.

    Args:
        robot: The robot (or a bare ``pin.Model``).
        q: Configuration (size nq; rad for revolute joints, m for prismatic ones).
            Defaults to the robot's reference posture ``q0``.

    Raises:
        ConfigurationError: ``q`` has the wrong size, holds NaN/inf, a
            free-flyer quaternion that is not of unit norm, or a revolute joint
            more than a turn (2π) outside its limits (degrees, most often).
        WrongTypeError: Pink's ``Configuration(model, data, q)``; write
            ``Configuration(model, q)``.
    """

    def __init__(self, robot: Robot | pin.Model, q: Any = None, *pink: Any) -> None:
        pink_call = _pink_call(q, pink)
        if pink_call is not None:
            raise WrongTypeError(pink_call)
        if isinstance(robot, pin.Model):
            robot = Robot(robot)
        foreign = _foreign(robot)
        if foreign is not None:
            raise WrongTypeError(f"Configuration expects a taskqp.Robot or a pin.Model; {foreign}")
        if not isinstance(robot, Robot):
            raise WrongTypeError(
                f"Configuration expects a taskqp.Robot (or a pin.Model), got "
                f"{type(robot).__name__}; load one with tq.Robot.from_example(...) or from_urdf"
            )
        self.robot = robot
        self.model: pin.Model = robot.model
        self._data: pin.Data = robot.model.createData()
        self._kinematics_valid = False
        self.nq = int(self.model.nq)
        self.nv = int(self.model.nv)
        self._com_valid = False
        self._com = np.zeros(3)
        self._com_jacobian = np.zeros((3, self.nv))
        self._frame_ids: dict[str, int] = {}
        #: ``G`` with ``v_extended = G v`` for a model with Pinocchio mimic joints
        #: (``data.J`` has a column per joint, theirs included), else None.
        self.tangent_map: np.ndarray | None = tangent_map(self.model)
        self._unit_slices = self._unit_norm_slices()
        self._revolute_q, self._revolute_names = self._revolute_entries()
        self._turn_lo, self._turn_hi = self._turn_bounds()
        self.update(robot.q0 if q is None else q)

    # ----------------------------------------------------------------- state
    @property
    def q(self) -> np.ndarray:
        """Read-only copy of the current configuration (size nq).

        Writing to it raises (numpy's "assignment destination is read-only"):
        the configuration changes only through :meth:`update` and
        :meth:`integrate_inplace`. Take ``cfg.q.copy()`` for a vector to edit.
        """
        return _read_only_copy(self._q)

    @property
    def has_model(self) -> bool:
        """True: this configuration carries a kinematic model."""
        return True

    @property
    def data(self) -> pin.Data:
        """Pinocchio's data at the current ``q``: joint Jacobians and frame placements.

        Computed on first read after each :meth:`update` / :meth:`integrate_inplace`
        (``pin.computeJointJacobians`` then ``pin.updateFramePlacements``).
        """
        if not self._kinematics_valid:
            pin.computeJointJacobians(self.model, self._data, self._q)
            pin.updateFramePlacements(self.model, self._data)
            self._kinematics_valid = True
        return self._data

    def _unit_norm_slices(self) -> list[tuple[str, int, int]]:
        """(joint name, start, length) of the q entries that must have unit norm."""
        out = []
        for j in range(1, self.model.njoints):
            joint = self.model.joints[j]
            kind = joint.shortname()
            if kind == "JointModelFreeFlyer":
                out.append((self.model.names[j], joint.idx_q + 3, 4))
            elif kind == "JointModelSpherical":
                out.append((self.model.names[j], joint.idx_q, 4))
            elif joint.nq == 2 and joint.nv == 1:  # continuous joints store (cos, sin)
                out.append((self.model.names[j], joint.idx_q, 2))
        return out

    def _revolute_entries(self) -> tuple[np.ndarray, list[str]]:
        """q indices and names of the revolute joints (one q entry each)."""
        idx, names = [], []
        for j in range(1, self.model.njoints):
            joint = self.model.joints[j]
            if joint.shortname() in _REVOLUTE and joint.nq == 1:
                idx.append(joint.idx_q)
                names.append(str(self.model.names[j]))
        return np.array(idx, dtype=int), names

    def _turn_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Per q entry, the range beyond which :meth:`check_turns` refuses (±inf: never).

        Made once from the model's limits at construction (the check is on every
        :meth:`update`): a limit edited afterwards is not seen by this check.
        """
        lo, hi = np.full(self.nq, -np.inf), np.full(self.nq, np.inf)
        idx = self._revolute_q
        lo[idx] = self.model.lowerPositionLimit[idx] - TURN
        hi[idx] = self.model.upperPositionLimit[idx] + TURN
        return lo, hi

    def check_q(self, q: Any, name: str = "q") -> np.ndarray:
        """Validate ``q`` for this model and return it as a float array.

        ``name`` is what messages call the vector (``"q"``, ``"the target of
        PostureTask 'rest'"``...).
        """
        try:
            q = as_finite_vector(q, name, self.nq)
        except Exception as exc:
            raise ConfigurationError(f"{exc} (robot {self.robot.name!r} has nq={self.nq})") from exc
        for joint, i, n in self._unit_slices:
            norm = float(np.sqrt(q[i : i + n] @ q[i : i + n]))
            if abs(norm - 1.0) > _QUAT_TOL:
                what = "quaternion" if n == 4 else "(cos, sin) pair"
                raise ConfigurationError(
                    f"the {what} of joint {joint!r} ({name}[{i}:{i + n}]) has norm "
                    f"{norm:.6g}, not 1; normalise it (pin.normalize) before use"
                )
        self.check_turns(q, name)
        return q

    def check_turns(self, q: np.ndarray, name: str = "q") -> None:
        """Refuse a revolute joint of ``q`` (size nq, rad) more than a turn outside its limits.

        The limits are the model's when the configuration was made; Pinocchio's
        "no limit" (±max double) never trips it.

        Raises:
            ConfigurationError: naming the joint, how far out it is, and the
                ``np.deg2rad`` hint when ``q`` looks like degrees.
        """
        # On every update: two comparisons (count_nonzero is cheaper than .any() here).
        if np.count_nonzero(np.less(q, self._turn_lo)) or np.count_nonzero(
            np.greater(q, self._turn_hi)
        ):
            raise ConfigurationError(self._turns_message(q, name))

    def _turns_message(self, q: np.ndarray, name: str) -> str:
        """The message of :meth:`check_turns` for a ``q`` it refuses."""
        idx = self._revolute_q
        lo = self._turn_lo[idx] + TURN
        hi = self._turn_hi[idx] - TURN
        qr = q[idx]
        far = np.flatnonzero((qr < lo - TURN) | (qr > hi + TURN))
        k = int(far[0])
        below = bool(qr[k] < lo[k])
        limit = lo[k] if below else hi[k]
        side = "below its lower" if below else "above its upper"
        others = f" (and {far.size - 1} more joint(s))" if far.size > 1 else ""
        in_rad = np.deg2rad(qr)
        if np.all((in_rad >= lo - _DEGREE_SLACK) & (in_rad <= hi + _DEGREE_SLACK)):
            what = "it" if idx.size == self.nq else "its revolute entries"
            hint = (
                "it looks like degrees (converted with np.deg2rad, every revolute joint is "
                f"within its limits): convert {what} with np.deg2rad"
            )
        else:
            hint = (
                "if it is in degrees, convert it with np.deg2rad; if not, check that its "
                "entries follow the model's joint order (robot.model.names)"
            )
        return (
            f"{name}[{int(idx[k])}] (joint {self._revolute_names[k]!r}) is {plain(qr[k])} rad, "
            f"{plain(abs(qr[k] - limit))} rad {side} limit {plain(limit)}{others}: more than "
            f"a turn (2π) outside, where no joint can be. taskqp takes radians; {hint}. "
            "(If the limits are wrong, fix them in robot.model before making the Configuration.)"
        )

    def update(self, q: Any) -> None:
        """Move to ``q``; the kinematics are computed once, when first read (:attr:`data`)."""
        self._move_to(self.check_q(q))

    def _move_to(self, q: np.ndarray) -> None:
        """:meth:`update` for a ``q`` known valid (finite, unit quaternions): no checks."""
        self._q = q
        # Tasks cache per-step quantities against this stamp, unique across configurations.
        self.version = next(_STAMPS)
        self._kinematics_valid = False
        self._com_valid = False

    # ------------------------------------------------------------ integration
    def integrate(self, v: Any, dt: float) -> np.ndarray:
        """Configuration reached by applying ``v`` (size nv) for ``dt`` s; ``self`` unchanged."""
        dt = check_dt(dt)
        v = as_finite_vector(v, "v", self.nv, copy=False)  # only read: v * dt is new
        return pin.integrate(self.model, self._q, v * dt)

    def integrate_inplace(self, v: Any, dt: float) -> None:
        """Apply ``v`` for ``dt`` s and update the kinematics."""
        # pin.integrate of a valid q by a finite v is valid (its quaternions come out of
        # the exponential map with unit norm), so q is not checked a second time.
        self._move_to(self.integrate(v, dt))

    # ---------------------------------------------------------------- frames
    def frame_id(self, name: str) -> int:
        """Index of a frame; raises :class:`FrameNotFoundError` listing near names."""
        fid = self._frame_ids.get(name)
        if fid is not None:
            return fid
        if not isinstance(name, str) or not self.model.existFrame(name):
            names = [f.name for f in self.model.frames]
            near = difflib.get_close_matches(str(name), names, n=5, cutoff=0.3) or names[-5:]
            raise FrameNotFoundError(
                f"robot {self.robot.name!r} has no frame {name!r}; nearest: "
                + ", ".join(repr(n) for n in near)
            )
        fid = int(self.model.getFrameId(name))
        self._frame_ids[name] = fid
        return fid

    def get_transform_frame_to_world(self, frame: str) -> pin.SE3:
        """Pose of ``frame`` in the world frame (copy)."""
        return self.data.oMf[self.frame_id(frame)].copy()

    def get_transform(self, source: str, dest: str) -> pin.SE3:
        """Pose of frame ``source`` in frame ``dest``: ``transform_source_to_dest`` (copy).

        ``T_dest⁻¹ · T_source`` with both poses in the world (Pink's and mink's name).
        """
        oMf = self.data.oMf
        return oMf[self.frame_id(dest)].actInv(oMf[self.frame_id(source)])

    def get_frame_jacobian(
        self, frame: str, reference: pin.ReferenceFrame = pin.LOCAL
    ) -> np.ndarray:
        """Frame Jacobian (6 x nv, linear rows first). Default: twist in the frame's own axes."""
        return pin.getFrameJacobian(self.model, self.data, self.frame_id(frame), reference)

    # ------------------------------------------------------------ com
    def _ensure_com(self) -> None:
        if not self._com_valid:
            # Its own forward pass at q: the placements of `data` need not be current.
            self._com_jacobian = pin.jacobianCenterOfMass(self.model, self._data, self._q, False)
            self._com = self._data.com[0].copy()
            self._com_valid = True

    def get_com_in_world(self) -> np.ndarray:
        """Centre of mass in the world frame (m)."""
        self._ensure_com()
        return self._com.copy()

    def get_com_jacobian(self) -> np.ndarray:
        """Jacobian of the CoM position in the world frame (3 x nv)."""
        self._ensure_com()
        return self._com_jacobian

    # ------------------------------------------------------------ joints
    def actuated_velocity_indices(self) -> np.ndarray:
        """Tangent indices of every joint but a free-flyer root (all of them on a fixed base)."""
        start = 6 if self.robot.has_floating_base else 0
        return np.arange(start, self.nv)

    def difference(self, q_from: Any, q_to: Any | None = None) -> np.ndarray:
        """Tangent vector ``q_to ⊖ q_from`` (default ``q_to`` = current q), size nv."""
        q_from = q_from if q_from is self.robot.q0 else self.check_q(q_from)
        q_to = self._q if q_to is None else self.check_q(q_to)
        return pin.difference(self.model, q_from, q_to)

    def __repr__(self) -> str:
        return f"Configuration({self.robot.name!r}, nq={self.nq}, nv={self.nv})"


class JointSpaceConfiguration:
    """A plain joint vector with no kinematic model (nq = nv = len(q)).

    Used for stacks whose tasks need no robot, such as random
    Jacobian examples (``LinearTask`` and ``GradientTask`` on joint-space costs).
    """

    robot = None
    model = None

    def __init__(self, q: Any) -> None:
        self._q = as_finite_vector(q, "q")
        if self._q.size == 0:
            raise ConfigurationError("q must have at least one entry")
        self.nq = self.nv = int(self._q.size)

    @property
    def q(self) -> np.ndarray:
        """Read-only copy of the joint vector (``cfg.q.copy()`` for one to edit)."""
        return _read_only_copy(self._q)

    @property
    def has_model(self) -> bool:
        """False: no kinematic model; frame, CoM and model-limit queries raise."""
        return False

    def update(self, q: Any) -> None:
        """Replace the joint vector (same size)."""
        self._q = as_finite_vector(q, "q", self.nq)

    def integrate(self, v: Any, dt: float) -> np.ndarray:
        """``q + v dt``."""
        return self._q + as_finite_vector(v, "v", self.nv) * check_dt(dt)

    def integrate_inplace(self, v: Any, dt: float) -> None:
        """Move to ``q + v dt``."""
        self._q = self.integrate(v, dt)

    def actuated_velocity_indices(self) -> np.ndarray:
        """Every index."""
        return np.arange(self.nv)

    def difference(self, q_from: Any, q_to: Any | None = None) -> np.ndarray:
        """``q_to - q_from``."""
        q_to = self._q if q_to is None else as_finite_vector(q_to, "q_to", self.nq)
        return q_to - as_finite_vector(q_from, "q_from", self.nq)

    def _needs_model(self, what: str) -> UnsupportedError:
        return UnsupportedError(
            f"{what} needs a robot model, but the configuration is a plain joint vector; "
            "pass tq.Configuration(robot, q) instead"
        )

    def frame_id(self, name: str) -> int:
        raise self._needs_model(f"frame {name!r}")

    def get_transform_frame_to_world(self, frame: str) -> pin.SE3:
        raise self._needs_model(f"frame {frame!r}")

    def get_transform(self, source: str, dest: str) -> pin.SE3:
        raise self._needs_model(f"frame {source!r}")

    def get_frame_jacobian(self, frame: str, reference: Any = None) -> np.ndarray:
        raise self._needs_model(f"frame {frame!r}")

    def get_com_in_world(self) -> np.ndarray:
        raise self._needs_model("the centre of mass")

    def get_com_jacobian(self) -> np.ndarray:
        raise self._needs_model("the centre of mass")

    def __repr__(self) -> str:
        return f"JointSpaceConfiguration(n={self.nq})"


class AnyConfiguration(Protocol):
    """What tasks, limits and formulations may read of a configuration.

    :class:`Configuration` (a robot model) and :class:`JointSpaceConfiguration`
    (a plain joint vector, whose model queries raise UnsupportedError) both
    provide it; a task written against this interface runs on either one that
    has what it asks for.
    """

    #: Size of ``q`` and of ``v``.
    nq: int
    nv: int

    @property
    def robot(self) -> Robot | None:
        """The robot (None for a plain joint vector)."""

    @property
    def model(self) -> Any:
        """The ``pin.Model`` (None for a plain joint vector)."""

    @property
    def q(self) -> np.ndarray:
        """Read-only copy of the configuration (size nq)."""

    @property
    def has_model(self) -> bool:
        """Whether frame, CoM and model-limit queries are available."""

    def update(self, q: Any) -> None:
        """Move to ``q`` (size nq)."""

    def integrate(self, v: Any, dt: float) -> np.ndarray:
        """Configuration reached by applying ``v`` (size nv) for ``dt`` s."""

    def integrate_inplace(self, v: Any, dt: float) -> None:
        """Apply ``v`` for ``dt`` s."""

    def actuated_velocity_indices(self) -> np.ndarray:
        """Tangent indices of the actuated joints."""

    def difference(self, q_from: Any, q_to: Any | None = None) -> np.ndarray:
        """Tangent vector ``q_to ⊖ q_from`` (size nv)."""

    def frame_id(self, name: str) -> int:
        """Index of a frame of the model."""

    def get_transform_frame_to_world(self, frame: str) -> pin.SE3:
        """Pose of ``frame`` in the world frame."""

    def get_transform(self, source: str, dest: str) -> pin.SE3:
        """Pose of frame ``source`` in frame ``dest``."""

    def get_frame_jacobian(self, frame: str, reference: Any = ...) -> np.ndarray:
        """Frame Jacobian (6 x nv)."""

    def get_com_in_world(self) -> np.ndarray:
        """Centre of mass in the world frame (m)."""

    def get_com_jacobian(self) -> np.ndarray:
        """Jacobian of the CoM position (3 x nv)."""


def as_configuration(cfg: Any) -> AnyConfiguration:
    """Accept a :class:`Configuration` or a plain array ``q`` (joint space).

    Raises:
        WrongTypeError: a :class:`Robot` (it has no current ``q``: solving at its
            reference posture would hide a forgotten configuration), a
            ``pin.Model`` or a Pink configuration, each with the spelling to use.
    """
    if isinstance(cfg, (Configuration, JointSpaceConfiguration)):
        return cfg
    if isinstance(cfg, (Robot, pin.Model)):
        what = f"the Robot {cfg.name!r}" if isinstance(cfg, Robot) else "a pin.Model"
        raise WrongTypeError(
            f"expected a configuration (where the robot is now), got {what}; pass "
            "tq.Configuration(robot, q), or tq.Configuration(robot) for its reference "
            "posture q0"
        )
    foreign = _foreign(cfg)
    if foreign is not None:
        raise WrongTypeError(f"expected a taskqp Configuration or a joint vector q; {foreign}")
    return JointSpaceConfiguration(cfg)
