"""Stacks: ordered priority levels, each a group of tasks.

``Stack([[feet], [com], [left_hand, right_hand], [posture]])`` puts the feet
first. Within a level, tasks combine by their costs; between levels, the
lexicographic and null-space formulations keep strict priority, and the
weighted formulation sums every task by its cost.

A flat list of two or more tasks, ``Stack([hand, posture])``, is refused: a
Pink user means one level where the tasks trade off by cost, a reader of
``Stack([[feet], [hands]])`` one level per task. Say which:
``Stack([[hand, posture]])`` (or :meth:`Stack.single`) for one level,
``Stack([[hand], [posture]])`` (or :meth:`Stack.one_per_level`) for strict
priorities.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any, cast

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

    Levels are nested lists: ``Stack([[hand, posture]])`` is one level where
    the two trade off by cost (what a Pink task list means), ``Stack([[hand],
    [posture]])`` two strict levels. A flat list of two or more tasks,
    ``Stack([hand, posture])``, could mean either and is refused with a
    :class:`~taskqp.exceptions.StackError` showing both; :meth:`single` and
    :meth:`one_per_level` build the two from a flat list explicitly. A task
    object may stand once in a stack.

    Args:
        levels: A sequence of levels, each a sequence of tasks (a level of one
            task may be the bare task, e.g. ``Stack([[feet], com, [posture]])``),
            or a single task.
        names: Optional label per level.

    Raises:
        StackError: no level, an empty level, an item that is not a task, the
            same task object twice, or a flat list of two or more bare tasks
            (ambiguous: the message shows both nested spellings).
    """

    def __init__(
        self,
        levels: Sequence[BaseTask | Iterable[BaseTask]],
        names: Sequence[str] | None = None,
    ) -> None:
        if isinstance(levels, BaseTask):
            levels = [levels]
        if isinstance(levels, str) or not isinstance(levels, Iterable):
            raise StackError(
                f"a stack is a list of levels, each a list of tasks; got {levels!r}. "
                "Write e.g. Stack([[hand], [posture]])"
            )
        levels = list(levels)
        if not levels:
            raise StackError("the stack is empty; give at least one level, e.g. Stack([[task]])")
        if len(levels) > 1 and all(isinstance(item, BaseTask) for item in levels):
            raise StackError(_flat_list_message(cast(list[BaseTask], levels)))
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
        _check_no_repeats(self.levels)

    @classmethod
    def single(cls, tasks: Iterable[BaseTask]) -> Stack:
        """One level holding every task, traded off by their costs (Pink's meaning of a list)."""
        return cls([list(tasks)])

    @classmethod
    def one_per_level(cls, tasks: Iterable[BaseTask]) -> Stack:
        """One level per task, the first the most important: ``[[t1], [t2], ...]``."""
        return cls([[t] for t in tasks])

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


def _flat_list_message(tasks: Sequence[BaseTask]) -> str:
    names = [t.name for t in tasks]
    one = "[[" + ", ".join(names) + "]]"
    each = "[" + ", ".join(f"[{n}]" for n in names) + "]"
    return (
        f"a flat list of tasks ({', '.join(repr(n) for n in names)}) is ambiguous: nest it. "
        f"One level where the tasks trade off by cost (what Pink's task list means): "
        f"Stack({one}) or Stack.single(tasks); one level per task, strict priorities in "
        f"list order: Stack({each}) or Stack.one_per_level(tasks)"
    )


def _check_no_repeats(levels: Sequence[Level]) -> None:
    """The same task object twice would count its rows twice (or fight itself across levels)."""
    seen: dict[int, Level] = {}
    for level in levels:
        for task in level.tasks:
            first = seen.get(id(task))
            if first is not None:
                where = (
                    f"twice in level {level.index}"
                    if first is level
                    else f"in level {first.index} and in level {level.index}"
                )
                raise StackError(
                    f"task {task.name!r} appears {where}; a task object may stand once in a "
                    "stack. Remove the repeat, or make a second task (e.g. with another cost) "
                    "if you mean two different objectives"
                )
            seen[id(task)] = level


def as_stack(stack: Stack | BaseTask | Sequence) -> Stack:
    """Accept a :class:`Stack`, a task, or a nested list of tasks (see :class:`Stack`)."""
    return stack if isinstance(stack, Stack) else Stack(cast(Any, stack))
