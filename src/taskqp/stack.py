"""Stacks: ordered priority levels, each a group of tasks.

``Stack([[feet], [com], [left_hand, right_hand], [posture]])`` puts the feet
first. Within a level, tasks combine by their costs; between levels, the
lexicographic and null-space formulations keep strict priority, and the
weighted formulation sums every task by its cost.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field

from .exceptions import StackError
from .tasks.task import BaseTask


@dataclass
class Level:
    """One priority level: tasks that share it, combined by their costs."""

    tasks: tuple[BaseTask, ...]
    name: str = ""
    index: int = field(default=0)
    _label: str | None = field(default=None, repr=False, compare=False)

    @property
    def has_inequalities(self) -> bool:
        """True if any task of the level is an inequality."""
        return any(t.is_inequality for t in self.tasks)

    @property
    def label(self) -> str:
        """``level 2 (com)``-style label for messages (built once: it is read every step)."""
        if self._label is None:
            names = self.name or ", ".join(t.name for t in self.tasks)
            self._label = f"level {self.index} ({names})"
        return self._label


class Stack:
    """Ordered priority levels, the first the most important.

    Args:
        levels: A sequence whose items are a task or a sequence of tasks.
        names: Optional label per level.

    Raises:
        StackError: no level, an empty level, or an item that is not a task.
    """

    def __init__(
        self,
        levels: Sequence[BaseTask | Iterable[BaseTask]],
        names: Sequence[str] | None = None,
    ) -> None:
        if isinstance(levels, BaseTask):
            levels = [levels]
        levels = list(levels)
        if not levels:
            raise StackError("the stack is empty; give at least one level, e.g. Stack([[task]])")
        if names is not None and len(names) != len(levels):
            raise StackError(f"{len(names)} level names for {len(levels)} levels")
        self.levels: list[Level] = []
        for i, item in enumerate(levels, start=1):
            tasks = (item,) if isinstance(item, BaseTask) else tuple(item)
            if not tasks:
                raise StackError(f"level {i} of the stack is empty; remove it or add a task")
            for t in tasks:
                if not isinstance(t, BaseTask):
                    raise StackError(
                        f"level {i} holds {t!r}, which is not a taskqp task "
                        "(FrameTask, PostureTask, LinearTask...)"
                    )
            self.levels.append(Level(tasks, names[i - 1] if names else "", i))

    @classmethod
    def single(cls, tasks: Iterable[BaseTask]) -> Stack:
        """One level holding every task (what the weighted formulation sums)."""
        return cls([list(tasks)])

    @property
    def tasks(self) -> list[BaseTask]:
        """Every task, level by level."""
        return [t for level in self.levels for t in level.tasks]

    def __len__(self) -> int:
        return len(self.levels)

    def __iter__(self) -> Iterator[Level]:
        return iter(self.levels)

    def __getitem__(self, i: int) -> Level:
        return self.levels[i]

    def __repr__(self) -> str:
        inner = "; ".join(", ".join(t.name for t in lv.tasks) for lv in self.levels)
        return f"Stack([{inner}])"


def as_stack(stack: Stack | BaseTask | Sequence) -> Stack:
    """Accept a :class:`Stack`, a task, or a nested list of tasks."""
    return stack if isinstance(stack, Stack) else Stack(stack)
