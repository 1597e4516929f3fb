"""A robot at one configuration, with its kinematics computed once per update.

Every task of a stack reads the same :class:`Configuration`, so joint Jacobians
and frame placements are computed once per control step. The centre of mass and
its Jacobian are computed on first use after each update.
"""

from __future__ import annotations

import difflib
import itertools
from typing import Any, Protocol

import numpy as np
import pinocchio as pin

from ._validation import as_finite_vector, check_dt
from .exceptions import (
    ConfigurationError,
    FrameNotFoundError,
    UnsupportedError,
    WrongTypeError,
)
from .robot import Robot

_QUAT_TOL = 1e-6
_STAMPS = itertools.count(1)


def _read_only_copy(q: np.ndarray) -> np.ndarray:
    out = q.copy()
    out.setflags(write=False)
    return out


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
        q: Configuration (size nq). Defaults to the robot's reference posture ``q0``.

    Raises:
        ConfigurationError: ``q`` has the wrong size, holds NaN/inf, or a
            free-flyer quaternion that is not of unit norm.
    """

    def __init__(self, robot: Robot | pin.Model, q: Any = None) -> None:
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
        self.data: pin.Data = robot.model.createData()
        self.nq = int(self.model.nq)
        self.nv = int(self.model.nv)
        self._com_valid = False
        self._com = np.zeros(3)
        self._com_jacobian = np.zeros((3, self.nv))
        self._frame_ids: dict[str, int] = {}
        self._unit_slices = self._unit_norm_slices()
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

    def check_q(self, q: Any) -> np.ndarray:
        """Validate ``q`` for this model and return it as a float array."""
        try:
            q = as_finite_vector(q, "q", self.nq)
        except Exception as exc:
            raise ConfigurationError(f"{exc} (robot {self.robot.name!r} has nq={self.nq})") from exc
        for name, i, n in self._unit_slices:
            norm = float(np.sqrt(q[i : i + n] @ q[i : i + n]))
            if abs(norm - 1.0) > _QUAT_TOL:
                what = "quaternion" if n == 4 else "(cos, sin) pair"
                raise ConfigurationError(
                    f"the {what} of joint {name!r} (q[{i}:{i + n}]) has norm {norm:.6g}, "
                    "not 1; normalise it (pin.normalize) before use"
                )
        return q

    def update(self, q: Any) -> None:
        """Move to ``q`` and recompute joint Jacobians and frame placements once."""
        self._move_to(self.check_q(q))

    def _move_to(self, q: np.ndarray) -> None:
        """:meth:`update` for a ``q`` known valid (finite, unit quaternions): no checks."""
        self._q = q
        # Tasks cache per-step quantities against this stamp, unique across configurations.
        self.version = next(_STAMPS)
        pin.computeJointJacobians(self.model, self.data, self._q)
        pin.updateFramePlacements(self.model, self.data)
        self._com_valid = False

    # ------------------------------------------------------------ integration
    def integrate(self, v: Any, dt: float) -> np.ndarray:
        """Configuration reached by applying ``v`` (size nv) for ``dt`` s; ``self`` unchanged."""
        dt = check_dt(dt)
        v = as_finite_vector(v, "v", self.nv)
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
            self._com_jacobian = pin.jacobianCenterOfMass(self.model, self.data, self._q, False)
            self._com = self.data.com[0].copy()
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
    """Accept a :class:`Configuration` or a plain array ``q`` (joint space)."""
    if isinstance(cfg, (Configuration, JointSpaceConfiguration)):
        return cfg
    if isinstance(cfg, Robot):
        return Configuration(cfg)
    foreign = _foreign(cfg)
    if foreign is not None:
        raise WrongTypeError(f"expected a taskqp Configuration or a joint vector q; {foreign}")
    return JointSpaceConfiguration(cfg)
