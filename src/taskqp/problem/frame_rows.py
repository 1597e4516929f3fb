"""The frame tasks of a layout, their rows written by the compiled kernel in one call.

A :class:`~taskqp.FrameTask`'s rows need the frame's placement, its Jacobian
in its own axes and the SE(3) log of the pose error with that log's Jacobian.
Through Pinocchio's Python API that is five calls and a product per task and
step; here Python only copies each frame's placement (and a target when it
changes) into fixed buffers, and the kernel computes every block from
Pinocchio's joint Jacobian ``data.J`` (computed once per step with the
kinematics): ``A = Jlog6(e) · Ad(T_frame⁻¹) J_world[:, support]``, ``e =
log6(T_target⁻¹ T_frame)``, ``b = −(gain/dt) e + b_ff`` (docs/theory,
eq-frame-rows). Only plain ``FrameTask`` instances take this path; subclasses
(which may change the error) go through their own methods.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, cast

import numpy as np

from .. import kernel
from ..tasks.frame import FrameTask


def batchable(task: object, configuration: Any) -> bool:
    """True if ``task``'s rows can come from the kernel's frame batch.

    On a model with Pinocchio mimic joints, only frames that no mimic joint
    moves: there ``data.J`` has a column per joint, a mimic joint's too, which
    only the frames it moves add (times its multiplier) into its primary's
    column; the batch reads one column per velocity entry, so the frames a
    mimic joint moves keep their own rows (Pinocchio's frame Jacobian does it).
    """
    if not (
        type(task) is FrameTask
        and not getattr(task, "lm_damping", 0.0)
        and kernel.available()
        and getattr(configuration, "has_model", False)
    ):
        return False
    if getattr(configuration, "tangent_map", None) is None:
        return True
    model = configuration.model
    try:
        frame_id = configuration.frame_id(cast(FrameTask, task).frame)
    except KeyError:
        return False  # the task's own rows raise the error that names the frame
    mimicking = {int(j) for j in model.mimicking_joints}
    return not mimicking.intersection(int(j) for j in model.supports[_parent(model, frame_id)])


def _parent(model: Any, frame_id: int) -> int:
    frame = model.frames[frame_id]
    parent = getattr(frame, "parentJoint", None)
    return int(frame.parent if parent is None else parent)  # older Pinocchio: .parent


def _own_columns(model: Any) -> np.ndarray | None:
    """``data.J``'s column for each velocity entry of a mimic model's other joints, or None.

    ``data.J[:, cols]`` is then the Jacobian in ``v``'s columns for every frame
    that no mimic joint moves (the only frames batched on such a model).
    """
    n_ext = int(getattr(model, "nvExtended", model.nv))
    if n_ext == model.nv:
        return None
    mimicking = {int(j) for j in model.mimicking_joints}
    cols = np.zeros(model.nv, dtype=np.intp)
    for jid in range(1, model.njoints):
        if jid in mimicking:
            continue
        joint = model.joints[jid]
        for k in range(joint.nv):
            cols[joint.idx_v + k] = joint.idx_vExtended + k
    return cols


def _support_columns(model: Any, frame_id: int) -> np.ndarray:
    """Velocity columns of the joints that move frame ``frame_id``."""
    cols: list[int] = []
    for joint_id in model.supports[_parent(model, frame_id)]:
        if joint_id == 0:
            continue
        joint = model.joints[joint_id]
        cols.extend(range(joint.idx_v, joint.idx_v + joint.nv))
    return np.array(cols, dtype=np.int64)


class FrameBatch:
    """Rows of several frame tasks, each into its block of a layout's ``A`` and ``b``.

    Args:
        blocks: ``(task, start, kept)`` per frame task: its first row in ``A`` and
            which of its six rows have a block (None: all).
        configuration: A configuration of the robot (frame ids, supports).
        A, b: The layout's row buffers (row-major, nv columns).
    """

    def __init__(
        self,
        blocks: Sequence[tuple[FrameTask, int, np.ndarray | None]],
        configuration: Any,
        A: np.ndarray,
        b: np.ndarray,
    ) -> None:
        model = configuration.model
        self.model = model
        k = len(blocks)
        self.tasks = [task for task, _, _ in blocks]
        self.frame_ids = [configuration.frame_id(task.frame) for task in self.tasks]
        kept = np.zeros((k, 6), dtype=np.uint8)
        for i, (_, _, rows) in enumerate(blocks):
            kept[i, :] = 1 if rows is None else 0
            if rows is not None:
                kept[i, rows] = 1
        supports = [_support_columns(model, fid) for fid in self.frame_ids]
        offsets = np.cumsum([0, *[s.size for s in supports]]).astype(np.int64)
        flat = np.concatenate(supports) if supports else np.zeros(0, dtype=np.int64)
        starts = np.array([start for _, start, _ in blocks], dtype=np.int64)
        self._rows = kernel.module().FrameRows(starts, kept, flat, offsets, int(model.nv))
        self.placements = np.zeros((k, 4, 4))
        self.targets = np.zeros((k, 4, 4))
        self.scale = np.zeros(k)
        self.feedforward = np.zeros((k, 6))
        self._rows.bind(A, b, self.placements, self.targets, self.scale, self.feedforward)
        self._columns = _own_columns(model)

    def fill(self, configuration: Any, dt: float) -> None:
        """Every frame block's rows at ``configuration`` (kinematics already updated)."""
        data = configuration.data
        oMf = data.oMf
        placements, scale = self.placements, self.scale
        for i, task in enumerate(self.tasks):
            # Read every step: a pose or twist may be changed in place, not only replaced.
            self.targets[i] = task.target_or_raise().homogeneous
            ff = task.feedforward_twist
            self.feedforward[i] = 0.0 if ff is None else ff
            placements[i] = oMf[self.frame_ids[i]].homogeneous
            scale[i] = -task.gain / dt
        self._rows.fill(self._jacobians(data))

    def _jacobians(self, data: Any) -> Any:
        """``data.J``, on a mimic model only its columns that are velocity entries."""
        return data.J if self._columns is None else data.J[:, self._columns]

    def fill_errors(self, data: Any) -> None:
        """``A = J`` and ``b = −e`` (gain 1, no feed-forward) from a ``pin.Data``.

        The rows of the errors themselves, for the position-level projection
        (:mod:`taskqp.problem.projection`): ``data.J`` and the tasks' frame
        placements already computed.
        """
        oMf = data.oMf
        for i, task in enumerate(self.tasks):
            self.targets[i] = task.target_or_raise().homogeneous
            self.placements[i] = oMf[self.frame_ids[i]].homogeneous
        self.scale.fill(-1.0)
        self.feedforward.fill(0.0)
        self._rows.fill(self._jacobians(data))
