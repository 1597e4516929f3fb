"""What a run measures of each task: one registered measurement per task type.

:func:`task_measurements` is a :func:`functools.singledispatch` function: each
task class has its measurement registered below, found along the class's MRO
(a subclass of :class:`~taskqp.FrameTask` is measured as a frame task), and a
task of your own gets its own with ``@task_measurements.register``. The
defaults: an equality task reports the norm of its error, an inequality task how
far the applied velocity lies outside its bounds.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from ..configuration import Configuration
from ..tasks import (
    CollisionAvoidanceTask,
    ComBoxTask,
    ComTask,
    DampingTask,
    FrameTask,
    GradientTask,
    LinearTask,
    PostureTask,
)
from ..tasks.task import BaseTask, InequalityTask, Task

#: ``(quantity, unit, fn(cfg, v) -> float)``: one measured quantity of a task, read
#: after each step at the configuration reached and with the velocity applied.
Measurement = tuple[str, str, Callable[[Configuration, np.ndarray], float]]


@dataclass(frozen=True)
class Channel:
    """One measured task quantity: ``level`` (1-based; 0 = hard constraints), task, what, unit."""

    level: int
    task: str
    quantity: str
    unit: str

    @property
    def label(self) -> str:
        """``"L2 frame:arm_left_7_link position"``."""
        return f"L{self.level} {self.task} {self.quantity}"

    @property
    def quantity_after_task(self) -> str:
        """The quantity without the word that ends the task's name.

        A gradient task named "joint-limit cost" measures a "cost value": read
        together they say "joint-limit cost value", not "cost cost value"; a
        posture task named "posture" measures its "posture": "" (nothing to add).
        """
        task_words, words = self.task.lower().split(), self.quantity.split()
        if task_words and words and task_words[-1] == words[0].lower():
            return " ".join(words[1:])
        return self.quantity


def _active(cost: Any, m: int) -> np.ndarray:
    return np.broadcast_to(np.asarray(cost, dtype=float), (m,)) > 0


def _box_violation(x: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> float:
    """Distance from ``x`` to the box (0 inside)."""
    return float(np.linalg.norm(np.maximum(0.0, lower - x) + np.maximum(0.0, x - upper)))


@functools.singledispatch
def task_measurements(task: BaseTask, dt: float) -> list[Measurement]:
    """``(quantity, unit, fn(cfg, v))`` for each quantity a run reports of ``task``.

    ``dt`` is the control period (s), for measurements that need the task's rows.
    A task type without a registered measurement reports nothing.
    """
    return []


@task_measurements.register
def _(task: Task, dt: float) -> list[Measurement]:
    return [("error", "", lambda c, v: float(np.linalg.norm(task.compute_error(c))))]


@task_measurements.register
def _(task: InequalityTask, dt: float) -> list[Measurement]:
    def violation(c: Configuration, v: np.ndarray) -> float:
        rows = task.compute_bounds(c, dt)
        # how far the applied v lies outside the bounds on A v
        Av = rows.A @ v
        return float(
            np.max(np.maximum(0.0, rows.lower - Av) + np.maximum(0.0, Av - rows.upper), initial=0.0)
        )

    return [("bound violation", "", violation)]


@task_measurements.register
def _(task: FrameTask, dt: float) -> list[Measurement]:
    probes: list[Measurement] = []
    pos = _active(task.position_cost, 3)
    rot = _active(task.orientation_cost, 3)
    root = getattr(task, "root", None)  # a RelativeFrameTask: poses in its root frame

    def pose_of(c: Configuration) -> pin.SE3:
        if root is None:
            return c.get_transform_frame_to_world(task.frame)
        return c.get_transform(task.frame, root)

    def position(c: Configuration, v: np.ndarray) -> float:
        # Measured on the translation itself (in the target's axes), not on the
        # log6 the task uses: log6 mixes in the rotation error.
        pose = pose_of(c)
        target = task.target_or_raise()
        delta = target.rotation.T @ (pose.translation - target.translation)
        return float(np.linalg.norm(delta[pos]))

    def orientation(c: Configuration, v: np.ndarray) -> float:
        pose = pose_of(c)
        target = task.target_or_raise()
        return float(np.linalg.norm(pin.log3(target.rotation.T @ pose.rotation)[rot]))

    if pos.any():
        probes.append(("position", "m", position))
    if rot.any():
        probes.append(("orientation", "rad", orientation))
    return probes


@task_measurements.register
def _(task: ComTask, dt: float) -> list[Measurement]:
    axes = _active(task.cost, 3)
    return [("position", "m", lambda c, v: float(np.linalg.norm(task.compute_error(c)[axes])))]


@task_measurements.register
def _(task: PostureTask, dt: float) -> list[Measurement]:
    return [("posture", "rad", lambda c, v: float(np.linalg.norm(task.compute_error(c))))]


@task_measurements.register
def _(task: GradientTask, dt: float) -> list[Measurement]:
    return [("cost value", "", lambda c, v: float(sum(w * fn.value(c) for w, fn in task.terms)))]


@task_measurements.register
def _(task: DampingTask, dt: float) -> list[Measurement]:
    return [("speed", "rad/s", lambda c, v: float(np.linalg.norm(v)))]


@task_measurements.register
def _(task: LinearTask, dt: float) -> list[Measurement]:
    return [("residual", "", lambda c, v: float(np.linalg.norm(task.A @ v - task.b)))]


@task_measurements.register
def _(task: ComBoxTask, dt: float) -> list[Measurement]:
    # read the box at each call: set_box() may move it during a run
    return [
        (
            "outside box",
            "m",
            lambda c, v: _box_violation(c.get_com_in_world(), task.lower, task.upper),
        )
    ]


@task_measurements.register
def _(task: CollisionAvoidanceTask, dt: float) -> list[Measurement]:
    # The damper's rows change with the configuration; what it promises is a distance.
    return [
        (
            "below safety distance",
            "m",
            lambda c, v: max(0.0, task.safety_distance - task.min_distance(c)),
        )
    ]
