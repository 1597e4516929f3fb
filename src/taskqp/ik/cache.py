"""What :func:`taskqp.ik.solve` builds once and keeps between calls.

A solve first builds its velocity :class:`~taskqp.Solver` (the stack's layout and the
one-call step bound to it), its goals, its :class:`~taskqp.Configuration` and the
robot's joint bounds: about a millisecond of Python, several times what the compiled
loop then spends iterating. A user solving in a loop (``task.set_target`` then
``ik.solve``) gets them back from here on the next call with the same robot, the same
stack (the same task objects, in the same levels, with the same settings) and the same
options. Targets, gains and costs are data, read again at every solve.

The key is honest: it names the robot and every task and limit by identity (the
entry holds them, so an identity cannot be taken by a new object while the entry
lives), each task's and limit's settings by value (a frame name, a damping, a limit's
gain or bounds: anything but the data above), and every option by type and value.
Anything that cannot be keyed (an option that is not hashable, a stack that is not
plain tasks) is solved without the cache. A kept setup gives bit for bit the result a
new one gives (tests/test_ik_cache.py): each solve resets the solver's state, and
what the step reads per solve (targets, gains, costs) it reads at every solve.

One setup serves one solve at a time: a solve takes it out, and puts it back when
done, so two threads never share one (a second thread builds its own).
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from typing import Any

import numpy as np
import pinocchio as pin

from ..robot import Robot
from ..stack import Stack
from ..tasks.task import BaseTask

#: Setups kept by one cache (least recently used dropped first).
CAPACITY = 8

#: Task attributes that are data, read at every solve (not part of the key).
TASK_DATA = frozenset(
    {"target", "gain", "cost", "position_cost", "orientation_cost", "feedforward_twist"}
)

#: Arrays up to this size are keyed by value; a larger one is not keyed (no cache).
_SMALL = 4096

_SCALARS = (str, int, float, bool, type(None), np.integer, np.floating, np.bool_)
_PLAIN = frozenset({str, int, float, bool, type(None)})


def _value(v: Any) -> Any:
    """``v`` as a hashable key: by type and value (arrays: shape, dtype, bytes)."""
    kind = type(v)
    if kind in _PLAIN or isinstance(v, _SCALARS):
        return (kind, v)
    if isinstance(v, np.ndarray) and v.size <= _SMALL:
        return (np.ndarray, v.shape, v.dtype.str, v.tobytes())
    if isinstance(v, (tuple, list)):
        return (kind, tuple(map(_value, v)))
    if isinstance(v, dict):
        return (dict, tuple((k, _value(x)) for k, x in sorted(v.items(), key=_by_key)))
    # Anything else may change in place without the key seeing it: no cache.
    raise TypeError("not keyed")


def _by_key(item: tuple[Any, Any]) -> str:
    return repr(item[0])


def _settings(obj: Any, skip: frozenset[str]) -> Any:
    """An object's public settings by value (its private caches change every call)."""
    return tuple(
        (k, _value(v))
        for k, v in vars(obj).items()
        if not k.startswith("_") and k not in skip and (v is None or not callable(v))
    )


def _task(task: Any) -> Any:
    if not isinstance(task, BaseTask):
        raise TypeError("not a task")
    # Non-scalar public attributes of a task (a posture target, a linear task's A) are
    # its data; the step checks their shapes when it reads them.
    return (
        type(task),
        id(task),
        tuple(
            (k, _value(v))
            for k, v in vars(task).items()
            if not k.startswith("_") and k not in TASK_DATA and isinstance(v, _SCALARS)
        ),
    )


def _levels(stack: Any) -> Any:
    """The stack's levels (as :class:`~taskqp.Stack` reads them) with their tasks' keys."""
    if isinstance(stack, Stack):
        # By identity too: the setup's solver holds this Stack, whose levels are a list
        # that could be edited after the setup was made.
        levels = tuple((lv.name, tuple(map(_task, lv.tasks))) for lv in stack.levels)
        return (Stack, id(stack), levels)
    if isinstance(stack, BaseTask):
        return (BaseTask, _task(stack))
    if not isinstance(stack, (list, tuple)):
        raise TypeError("not keyed")
    return (
        list,
        tuple(
            _task(lv) if isinstance(lv, BaseTask) else tuple(map(_task, lv))
            if isinstance(lv, (list, tuple)) else _value(lv)
            for lv in stack
        ),
    )  # fmt: skip


def _robot(robot: Any) -> Any:
    if isinstance(robot, Robot):
        return (Robot, id(robot), id(robot.model))
    if isinstance(robot, pin.Model):
        return (pin.Model, id(robot))
    raise TypeError("not keyed")


def solve_key(
    robot: Any,
    stack: Any,
    constraints: Any,
    limits: Any,
    settings: tuple[Any, ...],
    options: dict[str, Any],
) -> Any | None:
    """The key of a solve's setup, or None when it cannot be keyed (then no cache).

    ``settings``: :func:`~taskqp.ik.solve`'s own options, in a fixed order;
    ``options``: those it passes to the :class:`~taskqp.Solver`.
    """
    try:
        lims = None if limits is None else tuple(
            (type(lim), id(lim), _settings(lim, frozenset())) for lim in limits
        )  # fmt: skip
        cons = () if constraints is None else tuple(map(_task, constraints))
        opts = _value(options) if options else ()
        key = (_robot(robot), _levels(stack), cons, lims, tuple(map(_value, settings)), opts)
        hash(key)
    except TypeError:
        return None
    return key


class Entry:
    """A setup in the cache, with what its key names (held so that no identity is reused)."""

    __slots__ = ("holds", "setup")

    def __init__(self, setup: Any, holds: tuple) -> None:
        self.setup = setup
        self.holds = holds


class SolveCache:
    """Setups by key, at most :data:`CAPACITY`; safe to use from several threads."""

    def __init__(self, capacity: int = CAPACITY) -> None:
        self.capacity = capacity
        self._entries: OrderedDict[Any, Entry] = OrderedDict()
        self._lock = threading.Lock()
        #: Solves that found their setup here, and solves that built one (for tests).
        self.hits = 0
        self.misses = 0

    #: The key a solve's setup is kept under here (:func:`solve_key`).
    key = staticmethod(solve_key)

    def take(self, key: Any | None) -> Any:
        """The setup kept under ``key``, taken out (None: build one)."""
        if key is None:
            return None
        with self._lock:
            entry = self._entries.pop(key, None)
            if entry is None:
                self.misses += 1
                return None
            self.hits += 1
            return entry.setup

    def put(self, key: Any | None, setup: Any, holds: tuple) -> None:
        """Keep ``setup`` under ``key``; ``holds``: the objects the key names by identity."""
        if key is None:
            return
        with self._lock:
            self._entries[key] = Entry(setup, holds)
            self._entries.move_to_end(key)
            while len(self._entries) > self.capacity:
                self._entries.popitem(last=False)

    def clear(self) -> None:
        """Forget every setup (the next solves build theirs again), and the counts."""
        with self._lock:
            self._entries.clear()
            self.hits = self.misses = 0

    def __len__(self) -> int:
        return len(self._entries)


class OneProblemCache(SolveCache):
    """The setup of one batch worker's solves, which change nothing but their targets.

    A batch worker solves on its own copy of the problem (:mod:`taskqp.ik.units`) and
    only sets targets between solves, so every solve has the same key: it is not
    computed again (the model's limits are still checked, as for any kept setup).
    """

    def __init__(self) -> None:
        super().__init__(capacity=1)

    def key(self, *_: Any) -> Any | None:
        return "problem"


#: The cache of :func:`taskqp.ik.solve` calls in this process.
SOLVES = SolveCache()
