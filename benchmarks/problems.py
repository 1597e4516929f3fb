"""Benchmark problems declared once and built for both taskqp and Pink.

A :class:`Problem` names the robot, the tasks (with the same costs and gains
in both libraries), the priority level of each task for the hierarchical
methods, the limits, ``dt`` and the target trajectory. :func:`build_taskqp`
and :func:`build_pink` turn it into each library's objects, so that the two
sides solve the same problem and differ only in how they solve it.

Cost conventions match: both libraries minimise ``½‖diag(c)(J v − b)‖²`` per
task with ``b = −(gain/dt) e``; Pink's ``damping`` (on ``Δq = v dt``) equals
taskqp's weighted ``damping`` λ (on ``v``) because both objectives scale by
``1/dt²`` together.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from functools import cache
from typing import Any

import numpy as np
import pinocchio as pin

import taskqp as tq


@dataclass(frozen=True)
class TaskSpec:
    """One task, described independently of the library that will build it.

    Attributes:
        kind: ``"frame"``, ``"com"`` or ``"posture"``.
        name: Key used by trajectories and reports.
        frame: Frame name (frame tasks only).
        position_cost: Cost of the linear rows of a frame task (per m).
        orientation_cost: Cost of the angular rows of a frame task (per rad).
        cost: Cost of CoM / posture rows.
        gain: Fraction of the error removed per step.
        level: Priority level (0 first) for the hierarchical methods.
    """

    kind: str
    name: str
    frame: str | None = None
    position_cost: float = 1.0
    orientation_cost: float = 1.0
    cost: float = 1.0
    gain: float = 1.0
    level: int = 0


@dataclass(frozen=True)
class Problem:
    """A robot, its tasks and limits, and a target trajectory.

    Attributes:
        name: Label in tables.
        robot: Key of :func:`load_robot`.
        tasks: Tasks, with their priority levels.
        moving: Name of the task whose target follows the trajectory.
        trajectory: ``"circle"`` (radius ``amplitude`` m, period ``period`` s,
            in the world y–z plane) or ``"jump"`` (the target jumps by
            ``amplitude`` m along world y and back every ``period`` s).
        dt: Control period (s).
        config_gain: Gain of the configuration limit (Pink's ``config_limit_gain``).
        velocity_limit: Whether the model's velocity limits are enforced.
        damping: Tikhonov regulariser λ of the weighted QP (``½ λ‖v‖²``).
    """

    name: str
    robot: str
    tasks: tuple[TaskSpec, ...]
    moving: str
    trajectory: str = "circle"
    amplitude: float = 0.1
    period: float = 2.0
    dt: float = 0.005
    config_gain: float = 0.5
    velocity_limit: bool = True
    damping: float = 1e-12
    extra: dict = field(default_factory=dict, compare=False, hash=False)

    @property
    def levels(self) -> list[list[TaskSpec]]:
        """Tasks grouped by priority level (first level first)."""
        n = max(t.level for t in self.tasks) + 1
        return [[t for t in self.tasks if t.level == k] for k in range(n)]

    def with_trajectory(self, trajectory: str) -> Problem:
        """Same problem, other trajectory (the name says which)."""
        base = self.name.rsplit("/", 1)[0]
        return replace(self, trajectory=trajectory, name=f"{base}/{trajectory}")


# --------------------------------------------------------------------- robots
@cache
def _example(name: str) -> tq.Robot:
    return tq.Robot.from_example(name)


def planar_q0(n: int) -> np.ndarray:
    """A bent, non-singular posture of an n-link planar chain (1.5 rad total bend)."""
    return np.full(n, 1.5 / n)


@cache
def load_robot(key: str) -> tq.Robot:
    """``talos``, ``panda``, ``ur5`` or ``planar<n>`` (unit total length)."""
    if key.startswith("planar"):
        n = int(key[len("planar") :])
        robot = tq.Robot.planar(n_links=n, link_length=1.0 / n)
        robot.q0 = planar_q0(n)
        return robot
    robot = _example(key)
    if key == "ur5":
        # The SRDF has no reference posture; the neutral one is stretched out (singular).
        robot = tq.Robot(robot.model, np.array([0.0, -1.0, 1.5, -2.0, -1.57, 0.0]), name="ur5")
    return robot


# ----------------------------------------------------------------- problems
def panda(trajectory: str = "circle", posture: bool = True) -> Problem:
    """Panda reach: hand pose (+ posture), configuration and velocity limits."""
    tasks = [TaskSpec("frame", "hand", "panda_hand", 1.0, 1.0, level=0)]
    if posture:
        tasks.append(TaskSpec("posture", "posture", cost=1e-2, level=1))
    label = "panda" if posture else "panda_frame_only"
    return Problem(f"{label}/{trajectory}", "panda", tuple(tasks), "hand", trajectory)


def ur5(trajectory: str = "circle") -> Problem:
    """UR5: tool pose and posture."""
    tasks = (
        TaskSpec("frame", "tool", "tool0", 1.0, 1.0, level=0),
        TaskSpec("posture", "posture", cost=1e-2, level=1),
    )
    return Problem(f"ur5/{trajectory}", "ur5", tasks, "tool", trajectory)


def planar(n: int = 7, trajectory: str = "circle") -> Problem:
    """Planar chain: end-effector position, posture."""
    tasks = (
        TaskSpec("frame", "tip", "end_effector", 1.0, 0.0, level=0),
        TaskSpec("posture", "posture", cost=1e-2, level=1),
    )
    return Problem(
        f"planar{n}/{trajectory}", f"planar{n}", tasks, "tip", trajectory, amplitude=0.05
    )


#: The Talos whole-body tasks in priority order (soles / CoM / hands + torso / posture).
TALOS_TASKS: tuple[TaskSpec, ...] = (
    TaskSpec("frame", "left_sole", "left_sole_link", 10.0, 10.0, level=0),
    TaskSpec("frame", "right_sole", "right_sole_link", 10.0, 10.0, level=0),
    TaskSpec("com", "com", cost=10.0, level=1),
    TaskSpec("frame", "left_gripper", "gripper_left_base_link", 1.0, 1.0, level=2),
    TaskSpec("frame", "right_gripper", "gripper_right_base_link", 1.0, 1.0, level=2),
    TaskSpec("frame", "base", "base_link", 0.0, 1.0, level=2),
    TaskSpec("frame", "torso", "torso_2_link", 0.0, 1.0, level=2),
    TaskSpec("posture", "posture", cost=1e-2, level=3),
)


def talos(trajectory: str = "circle") -> Problem:
    """Talos whole body: 2 soles, 2 grippers, base and torso orientation, CoM, posture."""
    return Problem(f"talos/{trajectory}", "talos", TALOS_TASKS, "left_gripper", trajectory)


def talos_levels(n_levels: int, trajectory: str = "circle") -> Problem:
    """The eight Talos tasks split into ``n_levels`` contiguous priority levels (1–8)."""
    order = [
        "left_sole",
        "right_sole",
        "com",
        "left_gripper",
        "right_gripper",
        "torso",
        "base",
        "posture",
    ]
    by_name = {t.name: t for t in TALOS_TASKS}
    groups = np.array_split(np.arange(len(order)), n_levels)
    tasks = tuple(
        replace(by_name[order[i]], level=k) for k, group in enumerate(groups) for i in group
    )
    return Problem(f"talos_{n_levels}lv/{trajectory}", "talos", tasks, "left_gripper", trajectory)


def comparison_problems(trajectories: Sequence[str] = ("circle", "jump")) -> list[Problem]:
    """The side-by-side set: Panda, Talos, UR5, planar 7-link, each trajectory."""
    out = []
    for traj in trajectories:
        out += [panda(traj), talos(traj), ur5(traj), planar(7, traj)]
    # Frame task alone on a 7-DoF arm: the Hessian is singular but for λ (Pink + daqp fails here).
    out.append(panda("circle", posture=False))
    return out


# -------------------------------------------------------------- trajectory
def target_offset(problem: Problem, t: float) -> np.ndarray:
    """Offset (world frame, m) of the moving target from its initial position at time t."""
    a, T = problem.amplitude, problem.period
    if problem.trajectory == "circle":
        w = 2.0 * np.pi / T
        return np.array([0.0, a * np.sin(w * t), a * (1.0 - np.cos(w * t))])
    if problem.trajectory == "jump":
        up = int(np.floor(t / (T / 2.0))) % 2 == 1
        return np.array([0.0, a if up else 0.0, 0.0])
    raise ValueError(f"unknown trajectory {problem.trajectory!r}: 'circle' or 'jump'")


def moved(pose: pin.SE3, offset: np.ndarray) -> pin.SE3:
    """``pose`` translated by ``offset`` in the world frame."""
    out = pose.copy()
    out.translation = pose.translation + offset
    return out


# ---------------------------------------------------------------- builders
@dataclass
class Built:
    """One library's objects for a problem, with a hook to move the target."""

    configuration: object
    tasks: dict[str, object]
    limits: list
    initial_targets: dict[str, object]
    set_time: Callable[[float], None]


def _initial_targets(problem: Problem, robot: tq.Robot) -> dict[str, object]:
    """Targets at t = 0: each frame/CoM held where it is at q0; posture at q0."""
    cfg = tq.Configuration(robot)
    out: dict[str, object] = {}
    for spec in problem.tasks:
        if spec.kind == "frame":
            out[spec.name] = cfg.get_transform_frame_to_world(spec.frame)
        elif spec.kind == "com":
            out[spec.name] = cfg.get_com_in_world()
        else:
            out[spec.name] = robot.q0.copy()
    return out


def _mover(problem: Problem, task: object, start: object) -> Callable[[float], None]:
    def set_time(t: float) -> None:
        off = target_offset(problem, t)
        if isinstance(start, pin.SE3):
            task.set_target(moved(start, off))
        else:
            task.set_target(np.asarray(start) + off)

    return set_time


def build_taskqp(problem: Problem) -> Built:
    """taskqp tasks, limits and configuration for ``problem`` (targets at t = 0)."""
    robot = load_robot(problem.robot)
    targets = _initial_targets(problem, robot)
    tasks: dict[str, object] = {}
    for spec in problem.tasks:
        if spec.kind == "frame":
            task = tq.FrameTask(
                spec.frame,
                position_cost=spec.position_cost,
                orientation_cost=spec.orientation_cost,
                gain=spec.gain,
                name=spec.name,
            )
        elif spec.kind == "com":
            task = tq.ComTask(cost=spec.cost, gain=spec.gain, name=spec.name)
        elif spec.kind == "posture":
            task = tq.PostureTask(cost=spec.cost, gain=spec.gain, name=spec.name)
        else:
            raise ValueError(spec.kind)
        task.set_target(targets[spec.name])
        tasks[spec.name] = task
    limits = []
    if hasattr(tq, "ConfigurationLimit"):
        limits.append(tq.ConfigurationLimit(gain=problem.config_gain))
        if problem.velocity_limit:
            limits.append(tq.VelocityLimit())
    cfg = tq.Configuration(robot)
    return Built(
        cfg, tasks, limits, targets, _mover(problem, tasks[problem.moving], targets[problem.moving])
    )


def taskqp_stack(problem: Problem, built: Built) -> tq.Stack:
    """The hierarchy: one level per ``TaskSpec.level``."""
    return tq.Stack(
        [[built.tasks[s.name] for s in level] for level in problem.levels],
        names=["+".join(s.name for s in level) for level in problem.levels],
    )


def method_solver(problem: Problem, method: str, **options: Any) -> tuple[tq.Solver, Built]:
    """A taskqp Solver for ``method`` on a fresh build of ``problem``, and the build.

    Lexicographic: the hierarchy (:func:`taskqp_stack`). Weighted: every task in one
    level, damped by ``problem.damping`` unless ``options`` says otherwise.
    """
    built = build_taskqp(problem)
    if method == "lexicographic":
        stack = taskqp_stack(problem, built)
    else:
        stack = tq.Stack.single(list(built.tasks.values()))
        options.setdefault("damping", problem.damping)
    return tq.Solver(stack, method=method, limits=built.limits, **options), built


def build_pink(problem: Problem) -> Built:
    """Pink tasks, limits and configuration for ``problem`` (targets at t = 0)."""
    import pink
    from pink.limits import ConfigurationLimit, VelocityLimit
    from pink.tasks import ComTask, FrameTask, PostureTask

    robot = load_robot(problem.robot)
    targets = _initial_targets(problem, robot)
    model = robot.model
    tasks: dict[str, object] = {}
    for spec in problem.tasks:
        if spec.kind == "frame":
            task = FrameTask(
                spec.frame,
                position_cost=spec.position_cost,
                orientation_cost=spec.orientation_cost,
                gain=spec.gain,
            )
        elif spec.kind == "com":
            task = ComTask(cost=spec.cost, gain=spec.gain)
        else:
            task = PostureTask(cost=spec.cost, gain=spec.gain)
        task.set_target(targets[spec.name])
        tasks[spec.name] = task
    limits = [ConfigurationLimit(model, config_limit_gain=problem.config_gain)]
    if problem.velocity_limit:
        limits.append(VelocityLimit(model))
    cfg = pink.Configuration(model, model.createData(), robot.q0.copy())
    return Built(
        cfg, tasks, limits, targets, _mover(problem, tasks[problem.moving], targets[problem.moving])
    )
