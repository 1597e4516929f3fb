"""Pose task on a frame: SE(3) error via Pinocchio's log and its Jacobian."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .._validation import as_finite_vector, check_nonnegative, keyword_only
from ..configuration import AnyConfiguration
from ..exceptions import InvalidInputError, ShapeError, TaskDefinitionError, WrongTypeError
from ..kernel.se3 import jlog6, log6
from ._pink_names import PinkName
from .task import Task


def _axis_costs(cost: float | np.ndarray, what: str, frame: str) -> float | np.ndarray:
    """A cost for three rows: a scalar or one per axis (>= 0)."""
    checked = check_nonnegative(cost, what, frame)
    if np.ndim(checked) and np.size(checked) != 3:
        raise ShapeError(
            f"{what} of frame task {frame!r} has {np.size(checked)} entries; give a scalar "
            "or one per local axis (3)"
        )
    return checked


class FrameTask(Task):
    """Bring a frame to a target pose.

    The error is ``e = log6(T_target⁻¹ · T_frame)`` (6-vector, linear part first,
    in the frame's local axes; m and rad). Its Jacobian is
    ``Jlog6(T_target⁻¹ T_frame) · J_frame^LOCAL`` (6 x nv). In a compiled
    solver's layout the kernel computes both for every frame task at once
    (:mod:`taskqp.problem.frame_rows`).

    Args:
        frame: Frame name in the model.
        target: Target pose ``transform_target_to_world`` (``pin.SE3``), or None
            until :meth:`set_target` / :meth:`set_target_from_configuration`.
        position_cost: Cost of the three linear rows (scalar or per local axis), per m.
        orientation_cost: Cost of the three angular rows (scalar or per local axis), per rad.
        gain: Fraction of the error removed per step, in [0, 1].
        lm_damping: Levenberg–Marquardt damping (unitless, >= 0, as Pink's): the task
            then adds ``½ μ ‖v‖²`` with ``μ = lm_damping · ‖diag(c) · gain · e‖²`` to its
            level's objective, as ``nv`` extra rows ``√μ · I v ≈ 0`` after its six. It
            damps only while the error is large (an unreachable target). Frame tasks
            with damping are not batched by the compiled kernel.

    ``frame`` and ``target`` may be positional, the rest is keyword-only: Pink's
    ``FrameTask(frame, position_cost, orientation_cost)`` puts the costs where
    this class has the target (a number there is refused with the spelling).
    """

    #: Pink's name of :attr:`target`; refused with the taskqp spelling.
    transform_target_to_world = PinkName("target", "set_target(pose)")

    @keyword_only(
        2,
        "FrameTask(frame, position_cost, orientation_cost, lm_damping, gain)",
        "FrameTask(frame, target=pose, position_cost=1.0, orientation_cost=1.0, gain=1.0)",
    )
    def __init__(
        self,
        frame: str,
        target: pin.SE3 | None = None,
        *,
        position_cost: float | np.ndarray = 1.0,
        orientation_cost: float | np.ndarray = 1.0,
        gain: float = 1.0,
        name: str | None = None,
        lm_damping: float = 0.0,
    ) -> None:
        self.frame = frame
        self.lm_damping = float(check_nonnegative(lm_damping, "lm_damping", frame))
        self.position_cost = _axis_costs(position_cost, "position_cost", frame)
        self.orientation_cost = _axis_costs(orientation_cost, "orientation_cost", frame)
        super().__init__(self._costs(), gain, name or f"frame:{frame}")
        self.target: pin.SE3 | None = None
        self.feedforward_twist: np.ndarray | None = None
        self._cache_key: tuple | None = None
        self._cache = pin.SE3.Identity()
        if target is not None:
            self.set_target(target)

    def _costs(self) -> np.ndarray:
        out = np.concatenate(
            [
                np.broadcast_to(np.asarray(self.position_cost, dtype=float), (3,)),
                np.broadcast_to(np.asarray(self.orientation_cost, dtype=float), (3,)),
            ]
        )
        out.setflags(write=False)  # changed through set_position_cost / set_orientation_cost
        return out

    def set_position_cost(self, cost: float | np.ndarray) -> None:
        """Change the cost of the linear rows."""
        self.position_cost = _axis_costs(cost, "position_cost", self.frame)
        self.cost = self._costs()

    def set_orientation_cost(self, cost: float | np.ndarray) -> None:
        """Change the cost of the angular rows."""
        self.orientation_cost = _axis_costs(cost, "orientation_cost", self.frame)
        self.cost = self._costs()

    def set_target(self, target: pin.SE3) -> None:
        """Set the target pose (``transform_target_to_world``)."""
        if isinstance(target, np.ndarray) and target.shape == (4, 4):
            target = pin.SE3(target)
        if not isinstance(target, pin.SE3):
            pink = (
                "; a number here is Pink's order FrameTask(frame, position_cost, "
                "orientation_cost): write FrameTask(frame, position_cost=..., "
                "orientation_cost=...)"
                if np.ndim(target) == 0 and isinstance(target, (int, float, np.number))
                else ""
            )
            raise WrongTypeError(
                f"target of frame task {self.frame!r} must be a pin.SE3 (or a 4x4 matrix), "
                f"got {type(target).__name__}{pink}"
            )
        if not (np.all(np.isfinite(target.translation)) and np.all(np.isfinite(target.rotation))):
            raise InvalidInputError(f"target of frame task {self.frame!r} holds NaN or inf")
        self.target = target.copy()

    def set_target_from_configuration(self, configuration: AnyConfiguration) -> None:
        """Hold the frame where it is now."""
        self.set_target(configuration.get_transform_frame_to_world(self.frame))

    def set_feedforward(self, twist: np.ndarray | None) -> None:
        """Feed-forward twist of the target (6, local axes; m/s then rad/s), or None."""
        self.feedforward_twist = None if twist is None else as_finite_vector(twist, "twist", 6)

    def _error_transform(self, configuration: AnyConfiguration) -> pin.SE3:
        key = (getattr(configuration, "version", None), id(self.target))
        if key[0] is not None and self._cache_key == key:
            return self._cache
        self._cache = self._compute_error_transform(configuration)
        self._cache_key = key
        return self._cache

    def target_or_raise(self) -> pin.SE3:
        """The target pose; :class:`TaskDefinitionError` if none was set."""
        if self.target is None:
            raise TaskDefinitionError(
                f"frame task {self.frame!r} has no target; call set_target(pose) or "
                "set_target_from_configuration(cfg)"
            )
        return self.target

    def _compute_error_transform(self, configuration: AnyConfiguration) -> pin.SE3:
        target = self.target_or_raise()
        return target.actInv(configuration.get_transform_frame_to_world(self.frame))

    def compute_error(self, configuration: AnyConfiguration) -> np.ndarray:
        """``log6(T_target⁻¹ T_frame)`` (6; m, rad), then zeros for damping rows."""
        error = log6(self._error_transform(configuration))
        if self.lm_damping:
            error = np.concatenate([error, np.zeros(configuration.nv)])
        return error

    def compute_jacobian(self, configuration: AnyConfiguration) -> np.ndarray:
        """``Jlog6(T_target⁻¹ T_frame) J_frame^LOCAL`` (6 x nv), then ``√μ I`` with damping."""
        err = self._error_transform(configuration)
        if not self.lm_damping:
            return self._jacobian_at(err, configuration)
        return self._damped(log6(err), self._jacobian_at(err, configuration))[1]

    def _jacobian_at(self, err: pin.SE3, configuration: AnyConfiguration) -> np.ndarray:
        return jlog6(err) @ configuration.get_frame_jacobian(self.frame, pin.LOCAL)

    def compute_error_and_jacobian(
        self, configuration: AnyConfiguration
    ) -> tuple[np.ndarray, np.ndarray]:
        """One error transform for both (the per-step cache is for separate calls).

        Reads the frame's placement in place (no copy): this runs once per task
        and control step. With ``lm_damping`` the damping rows follow the six.
        """
        target = self.target_or_raise()
        # A frame needs a robot model: configuration is a Configuration here.
        model, data = configuration.model, configuration.data  # type: ignore[attr-defined]
        fid = configuration.frame_id(self.frame)
        err = target.actInv(data.oMf[fid])
        jacobian = jlog6(err) @ pin.getFrameJacobian(model, data, fid, pin.LOCAL)
        return self._damped(log6(err), jacobian)

    def _damped(self, error: np.ndarray, jacobian: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(error, jacobian)`` with, under ``lm_damping``, the rows ``√μ I v ≈ 0`` appended."""
        if not self.lm_damping:
            return error, jacobian
        weighted = np.asarray(self.cost, dtype=float)[:6] * (self.gain * error[:6])
        mu = self.lm_damping * float(weighted @ weighted)
        nv = jacobian.shape[1]
        return (
            np.concatenate([error, np.zeros(nv)]),
            np.vstack([jacobian, np.sqrt(mu) * np.eye(nv)]),
        )

    def row_costs(self, m: int) -> np.ndarray:
        """The six costs, then cost 1 for each damping row (``lm_damping`` > 0)."""
        if not self.lm_damping or m == 6:
            return super().row_costs(m)
        cached = getattr(self, "_damped_costs", None)
        if cached is not None and cached[0] is self.cost and cached[1] == m:
            return cached[2]
        out = np.concatenate([super().row_costs(6), np.ones(m - 6)])
        out.setflags(write=False)
        self._damped_costs = (self.cost, m, out)
        return out

    def compute_feedforward(self, configuration: AnyConfiguration) -> np.ndarray | None:
        ff = self.feedforward_twist
        if ff is not None and self.lm_damping:
            ff = np.concatenate([ff, np.zeros(configuration.nv)])
        return ff

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.frame!r}, gain={self.gain})"
