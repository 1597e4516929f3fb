"""Targets of a batch: checked once in the caller's process, applied to a task stack per solve.

A target item is either a bare target for the batch's one target task (a ``pin.SE3``
or a 4x4 pose for a frame task, a 3-vector for a CoM task, ...) or a mapping
``{task name: target}`` for several tasks at once.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidInputError, ShapeError, TaskqpError
from ..stack import Stack
from ..tasks import ComTask, FrameTask, PostureTask
from ..tasks.task import BaseTask

Item = dict[str, Any]


def targetable(stack: Stack, constraints: Sequence[BaseTask]) -> dict[str, BaseTask]:
    """Tasks that take a target (``set_target``), by name."""
    return {t.name: t for t in [*constraints, *stack.tasks] if hasattr(t, "set_target")}


def default_task(tasks: Mapping[str, BaseTask], task: str | None) -> str | None:
    """The task bare target items go to: ``task`` if given, else the one frame or CoM task."""
    if task is not None:
        if task not in tasks:
            raise InvalidInputError(
                f"task={task!r} names no task with a target; tasks: {', '.join(map(repr, tasks))}"
            )
        return task
    reaching = [n for n, t in tasks.items() if isinstance(t, (FrameTask, ComTask))]
    return reaching[0] if len(reaching) == 1 else None


def _as_target(task: BaseTask, value: Any) -> Any:
    """``value`` in the form the task's ``set_target`` takes, or a ShapeError saying why not."""
    if isinstance(task, FrameTask):
        if isinstance(value, pin.SE3):
            return value
        arr = np.asarray(value, dtype=float)
        if arr.shape != (4, 4):
            raise ShapeError(f"a frame task's target is a pin.SE3 or a 4x4 pose, got {arr.shape}")
        return pin.SE3(arr)
    if isinstance(task, (ComTask, PostureTask)):
        return np.asarray(value, dtype=float)
    return value


def normalise(
    targets: Any, tasks: Mapping[str, BaseTask], default: str | None, where: str
) -> list[Item]:
    """Every item as ``{task name: target}``, checked by the tasks' own ``set_target``.

    Raises:
        InvalidInputError: an empty sequence, an item for an unknown task, a bare item
            with no single target task, or a target of the wrong shape (named by index).
    """
    if isinstance(targets, np.ndarray) and targets.ndim == 2 and targets.shape == (4, 4):
        raise ShapeError(f"{where} is one 4x4 pose; pass a sequence of poses, e.g. [pose]")
    try:
        n = len(targets)
    except TypeError as exc:
        raise InvalidInputError(f"{where} must be a sequence of targets, got {targets!r}") from exc
    if n == 0:
        raise InvalidInputError(f"{where} is empty; give at least one target")
    out: list[Item] = []
    for i in range(n):
        raw = targets[i]
        item = dict(raw) if isinstance(raw, Mapping) else None
        if item is None:
            if default is None:
                raise InvalidInputError(
                    f"{where}[{i}] is a bare target but the stack has no single frame or CoM "
                    f"task to give it to; pass task='name' or items {{name: target}} "
                    f"(tasks: {', '.join(map(repr, tasks))})"
                )
            item = {default: raw}
        for name, value in item.items():
            if name not in tasks:
                raise InvalidInputError(
                    f"{where}[{i}] names task {name!r}, which takes no target here; "
                    f"tasks: {', '.join(map(repr, tasks))}"
                )
            try:
                value = _as_target(tasks[name], value)
                tasks[name].set_target(value)  # type: ignore[attr-defined]
            except TaskqpError as exc:
                raise type(exc)(f"{where}[{i}] for task {name!r}: {exc}") from exc
            except (TypeError, ValueError) as exc:
                raise InvalidInputError(f"{where}[{i}] for task {name!r}: {exc}") from exc
            item[name] = value
        out.append(item)
    return out


def apply(item: Item, tasks: Mapping[str, BaseTask]) -> None:
    """Set each task of ``item`` to its target (already checked by :func:`normalise`)."""
    for name, value in item.items():
        tasks[name].set_target(value)  # type: ignore[attr-defined]
