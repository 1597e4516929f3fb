"""One equality task's rows, as the layout reads them."""

from __future__ import annotations

from typing import cast

from ..configuration import AnyConfiguration
from ..tasks.task import (
    BaseTask,
    Task,
    TaskRows,
)


def rows_of(task: BaseTask, configuration: AnyConfiguration, dt: float) -> TaskRows:
    """An equality task's rows; Task's own rows unchecked (the caller checks the stack)."""
    task = cast(Task, task)
    if task.feedback_rows:
        return task.compute_rows_unchecked(configuration, dt)
    return task.compute_rows(configuration, dt)
