"""Many IK solves: targets one by one, or clips solved in order, warm-started frame to frame.

The robot, the stack and the options are pickled once; every worker (the caller's
process, a local process, a thread of this process or a Ray worker) unpickles its
own copy and solves its share of the work with the same function, keeping one solve
setup for all of it (:mod:`taskqp.ik.cache`). Threads share the process: they run in
parallel while a solve is in compiled code (the compiled IK loop releases the GIL for
the whole iteration), and take turns in the Python around it. Work unit ``i`` (a target
or a clip) draws its random numbers from ``SeedSequence(seed).spawn``-style children
keyed by ``i``, so the results depend on the seed and the input, not on how the work
was split.
"""

from __future__ import annotations

import math
import multiprocessing
import pickle
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor, as_completed
from contextlib import contextmanager
from typing import Any

import numpy as np

from .._validation import as_list
from ..configuration import Configuration
from ..exceptions import InvalidInputError, ShapeError, UnsupportedError
from ..robot import Robot
from ..stack import Stack, as_stack
from ..tasks import FrameTask
from ..tasks.task import BaseTask
from . import targets as _targets
from .result import BatchResult, IKResult
from .solve import as_robot
from .units import Problem, Unit, solve_units

#: Engines accepted by ``engine=``.
ENGINES = ("process", "threads", "ray")


# ------------------------------------------------------------- local processes
_WORKER_PROBLEM: Problem | None = None


def _init_worker(payload: bytes) -> None:
    global _WORKER_PROBLEM
    _WORKER_PROBLEM = pickle.loads(payload)


def _worker_chunk(units: Sequence[Unit]) -> list[tuple[int, list[IKResult]]]:
    assert _WORKER_PROBLEM is not None, "worker started without its problem"
    return solve_units(_WORKER_PROBLEM, units)


def _start_method() -> str:
    # fork starts a worker in milliseconds with taskqp already imported; elsewhere spawn.
    methods = multiprocessing.get_all_start_methods()
    return "fork" if sys.platform.startswith("linux") and "fork" in methods else "spawn"


def _run_processes(
    payload: bytes, chunks: list[list[Unit]], workers: int, done: Callable[[int], None]
) -> Iterator[tuple[int, list[IKResult]]]:
    ctx = multiprocessing.get_context(_start_method())
    with ProcessPoolExecutor(
        max_workers=workers, mp_context=ctx, initializer=_init_worker, initargs=(payload,)
    ) as pool:
        futures = {pool.submit(_worker_chunk, chunk): len(chunk) for chunk in chunks}
        for future in as_completed(futures):
            for entry in future.result():
                done(len(entry[1]))
                yield entry


# ------------------------------------------------------------- local threads
_THREAD = threading.local()


def _thread_chunk(payload: bytes, units: Sequence[Unit]) -> list[tuple[int, list[IKResult]]]:
    # Each thread solves on its own copy (tasks and limits keep per-solve state).
    if getattr(_THREAD, "payload", None) is not payload:
        _THREAD.problem, _THREAD.payload = pickle.loads(payload), payload
    return solve_units(_THREAD.problem, units)


def _run_threads(
    payload: bytes, chunks: list[list[Unit]], workers: int, done: Callable[[int], None]
) -> Iterator[tuple[int, list[IKResult]]]:
    with ThreadPoolExecutor(max_workers=workers, thread_name_prefix="taskqp-ik") as pool:
        futures = [pool.submit(_thread_chunk, payload, chunk) for chunk in chunks]
        for future in as_completed(futures):
            for entry in future.result():
                done(len(entry[1]))
                yield entry


# ---------------------------------------------------------------- the front door
def _check_workers(workers: Any) -> int:
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise InvalidInputError(f"workers must be an integer >= 1, got {workers!r}")
    return int(workers)


def _starts(q_init: Any, n: int, robot: Robot, what: str) -> list[np.ndarray | str | None]:
    """One start per unit: None (q0), "random", one q for all, or one row per unit."""
    if q_init is None:
        return [None] * n
    if isinstance(q_init, str):
        if q_init != "random":
            raise InvalidInputError(f"q_init={q_init!r}: pass None, 'random', or configurations")
        return ["random"] * n
    arr = np.asarray(q_init, dtype=float)
    if arr.ndim == 1:
        Configuration(robot, arr)  # a clear error on a bad q, here rather than in a worker
        return [arr] * n
    if arr.ndim != 2 or arr.shape != (n, robot.nq):
        raise ShapeError(
            f"q_init has shape {arr.shape}; give one configuration (nq={robot.nq}) or one per "
            f"{what} ({n}, {robot.nq})"
        )
    for row in arr:
        Configuration(robot, row)
    return list(arr)


def _check_frames(problem: Problem) -> None:
    cfg = Configuration(problem.robot)
    for t in [*problem.constraints, *problem.stack.tasks]:
        if isinstance(t, FrameTask):
            cfg.frame_id(t.frame)  # FrameNotFoundError naming the frame and its neighbours


@contextmanager
def _progress_bar(enabled: bool, total: int, label: str) -> Iterator[Callable[[int], None]]:
    if not enabled:
        yield lambda n: None
        return
    from rich.progress import Progress

    with Progress(transient=False) as bar:
        task = bar.add_task(label, total=total)
        yield lambda n: bar.advance(task, n)


def solve_batch(
    robot: Robot | Any,
    stack: Stack | Sequence,
    targets: Sequence[Any] | None = None,
    *,
    clips: Sequence[Sequence[Any]] | None = None,
    task: str | None = None,
    q_init: Any = None,
    seed: int | None = 0,
    workers: int = 1,
    engine: str = "process",
    address: str | None = None,
    chunk_size: int | None = None,
    progress: bool = False,
    constraints: Sequence[BaseTask] | None = None,
    **options: Any,
) -> BatchResult:
    """Solve many targets (or clips of targets) with :func:`taskqp.ik.solve`, in parallel.

    Args:
        robot: The robot (or a ``pin.Model``).
        stack: The task stack; the tasks the targets go to are set per solve (the
            caller's tasks are not modified: workers get copies).
        targets: One item per solve: a bare target for the stack's one frame or CoM
            task (a ``pin.SE3`` or a 4x4 pose; a 3-vector for a CoM task), or a mapping
            ``{task name: target}``. An ``(N, 4, 4)`` array is N poses.
        clips: Instead of ``targets``: sequences of items, each solved in order, frame
            k starting from frame k-1's solution (retargeting a motion clip).
        task: Name of the task bare items go to (default: the one frame or CoM task).
        q_init: Start of each target (or of each clip's first frame): None (the robot's
            ``q0``), ``"random"`` (drawn within the limits from the unit's seed), one
            configuration (nq) for all, or one per unit (N x nq).
        seed: Root seed. Unit ``i`` uses child ``i`` of ``SeedSequence(seed)``, so
            results are the same for any ``workers``, ``chunk_size`` and ``engine``.
        workers: Local processes (``engine="process"``; 1 solves in this process),
            threads of this process (``engine="threads"``), or CPUs of a Ray instance
            started here.
        engine: ``"process"`` (this machine), ``"threads"`` (this process: no start-up
            and no pickling of results; threads run in parallel while a solve iterates
            in the compiled loop, :mod:`taskqp.ik.kernel_loop`, about half of a Panda
            solve's time, and take turns in the Python around it and in solves that
            iterate in Python: custom tasks, hard constraints, a sampler) or ``"ray"``
            (needs ``taskqp[distributed]``).
        address: With ``engine="ray"``: the cluster (``"ray://head:10001"``, ``"head:6379"``,
            ``"auto"``); None starts Ray on this machine.
        chunk_size: Units sent to a worker at a time (default: about four chunks per
            worker); it changes the speed, never the results.
        progress: Show a progress bar.
        constraints: Hard constraints of every solve (as in :func:`taskqp.ik.solve`).
        **options: Passed to :func:`taskqp.ik.solve` (``max_iterations``, ``tolerance``,
            ``method``...). They are pickled: a ``sampler`` must be a module-level function.

    Returns:
        A :class:`BatchResult` in input order: one :class:`IKResult` per target, or one
        list of results per clip.

    Raises:
        TaskqpError: bad input, found before any solve: no or empty targets (or both
            targets and clips), a target of the wrong shape, an unknown frame or task,
            a bad ``q_init``, an unknown engine; :class:`~taskqp.exceptions.ClusterError`
            when a Ray address does not answer.
    """
    robot = as_robot(robot)
    stack = as_stack(stack)
    workers = _check_workers(workers)
    _check_engine(engine, address, targets, clips)
    seed = _root_seed(seed)
    payload = _packed(Problem(robot, stack, as_list(constraints), dict(options)))
    groups = _groups(pickle.loads(payload), targets, clips, task)
    starts = _starts(q_init, len(groups), robot, "clip" if clips is not None else "target")
    units = _units(groups, starts, seed)
    chunks = _chunks(units, chunk_size, workers)
    total = sum(len(u.items) for u in units)

    results: list[list[IKResult] | None] = [None] * len(units)
    with _progress_bar(progress, total, "IK solves") as done:
        for index, res in _stream(engine, payload, chunks, workers, address, done):
            results[index] = res
    flat = [r if clips is not None else r[0] for r in results if r is not None]
    serial = engine in ("process", "threads") and workers == 1
    return BatchResult(flat, engine="serial" if serial else engine, workers=workers)


def _check_engine(engine: str, address: str | None, targets: Any, clips: Any) -> None:
    if engine not in ENGINES:
        raise UnsupportedError(f"engine={engine!r}: choose one of {', '.join(ENGINES)}")
    if address is not None and engine != "ray":
        raise InvalidInputError("address= is for engine='ray'; drop it or pass engine='ray'")
    if (targets is None) == (clips is None):
        raise InvalidInputError("pass either targets=[...] or clips=[[...], ...], not both")


def _root_seed(seed: int | None) -> int:
    """The root seed; None draws one, once, so every worker shares it."""
    if seed is None:
        fresh = np.random.SeedSequence().entropy
        return int(fresh) % 2**63  # type: ignore[arg-type]
    return seed


def _packed(problem: Problem) -> bytes:
    """The problem pickled once, for every worker."""
    try:
        return pickle.dumps(problem)
    except (pickle.PicklingError, TypeError, AttributeError) as exc:
        raise InvalidInputError(
            f"the robot, stack or options cannot be sent to workers ({exc}); a sampler or "
            "custom task must be defined at module level"
        ) from exc


def _groups(
    scratch: Problem,
    targets: Sequence[Any] | None,
    clips: Sequence[Sequence[Any]] | None,
    task: str | None,
) -> list[list[Any]]:
    """Each unit's items, checked on ``scratch`` (a copy: the caller's tasks stay as they are)."""
    _check_frames(scratch)
    tasks = _targets.targetable(scratch.stack, scratch.constraints)
    default = _targets.default_task(tasks, task)
    if clips is not None:
        if len(clips) == 0:
            raise InvalidInputError("clips is empty; give at least one clip")
        return [_targets.normalise(c, tasks, default, f"clips[{i}]") for i, c in enumerate(clips)]
    assert targets is not None
    return [[item] for item in _targets.normalise(targets, tasks, default, "targets")]


def _units(groups: list[list[Any]], starts: list[np.ndarray | str | None], seed: int) -> list[Unit]:
    """Unit ``i``: its items, its start, and child ``i`` of the root seed."""
    root = np.random.SeedSequence(seed)
    return [
        Unit(i, items, start, np.random.SeedSequence(root.entropy, spawn_key=(i,)))
        for i, (items, start) in enumerate(zip(groups, starts, strict=True))
    ]


def _chunks(units: list[Unit], chunk_size: int | None, workers: int) -> list[list[Unit]]:
    """Units sent to a worker at a time (default about four chunks per worker)."""
    if chunk_size is None:
        chunk_size = max(1, math.ceil(len(units) / (4 * workers)))
    elif isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1:
        raise InvalidInputError(f"chunk_size must be an integer >= 1, got {chunk_size!r}")
    return [units[i : i + chunk_size] for i in range(0, len(units), chunk_size)]


def _stream(
    engine: str,
    payload: bytes,
    chunks: list[list[Unit]],
    workers: int,
    address: str | None,
    done: Callable[[int], None],
) -> Iterator[tuple[int, list[IKResult]]]:
    """The results as they come: from Ray, from this process, or from local processes."""
    if engine == "ray":
        from .ray_engine import run_ray

        return run_ray(payload, chunks, workers, address, done)
    if workers == 1:
        return _serial(pickle.loads(payload), chunks, done)
    if engine == "threads":
        return _run_threads(payload, chunks, workers, done)
    return _run_processes(payload, chunks, workers, done)


def _serial(
    problem: Problem, chunks: list[list[Unit]], done: Callable[[int], None]
) -> Iterator[tuple[int, list[IKResult]]]:
    # A fresh copy, unpickled as a worker's is: the same start, the same results.
    for chunk in chunks:
        for entry in solve_units(problem, chunk):
            done(len(entry[1]))
            yield entry
