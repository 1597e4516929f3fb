"""Reachability maps: solve IK to every point of a planar grid and record what was reached.

The grid is a slice through the workspace: two world axes spanned, the third held
at one value. Each point is a position target for one frame task (its orientation
kept as the task's target orientation, or left free); the map records per point
whether IK converged, the position error, the iterations, and the translational
manipulability at the solution.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..configuration import Configuration
from ..exceptions import InvalidInputError
from ..linalg import nullspace_projector
from ..robot import Robot
from ..stack import Stack
from ..tasks import ComBoxTask, FrameTask
from ..tasks.task import BaseTask, Task
from .batch import solve_batch
from .goals import REGULARISERS
from .result import BatchResult

AXES = "xyz"


@dataclass(frozen=True)
class GridAxis:
    """One spanned axis of the slice: world axis ``name`` from ``lower`` to ``upper`` (m)."""

    name: str
    lower: float
    upper: float
    count: int

    @classmethod
    def parse(cls, text: str) -> GridAxis:
        """``"x=-0.8:0.8:41"`` → axis x, 41 points from -0.8 to 0.8 m."""
        name, sep, rest = text.partition("=")
        parts = rest.split(":")
        if not sep or name not in AXES or len(parts) != 3:
            raise InvalidInputError(
                f"grid axis {text!r}: write AXIS=LOWER:UPPER:COUNT with AXIS one of x, y, z, "
                "e.g. x=-0.8:0.8:41"
            )
        try:
            lower, upper, count = float(parts[0]), float(parts[1]), int(parts[2])
        except ValueError as exc:
            raise InvalidInputError(f"grid axis {text!r}: {exc}") from exc
        if count < 1 or not (np.isfinite(lower) and np.isfinite(upper)) or upper < lower:
            raise InvalidInputError(
                f"grid axis {text!r}: need LOWER <= UPPER (finite, m) and COUNT >= 1"
            )
        return cls(name, lower, upper, count)

    @property
    def values(self) -> np.ndarray:
        """The axis' coordinates (count, m)."""
        return np.linspace(self.lower, self.upper, self.count)


@dataclass
class ReachMap:
    """A reachability slice; arrays are indexed ``[i, j]`` = (first axis, second axis).

    Attributes:
        frame: The frame that reaches.
        axes: The two spanned axes' names; ``fixed`` the third one's name and value (m).
        first, second: Coordinates along each spanned axis (m).
        points: Target positions (n1, n2, 3; m, world).
        success: IK converged at the point.
        position_error: Distance from the frame to the point at the solution (m).
        manipulability: √det(J N Jᵀ) of the frame's translational Jacobian (world axes the
            frame can move along at all, see :func:`moving_axes`; N the null space of the
            hard constraints) at the solution; NaN where IK failed.
        iterations: Velocity solves spent per point.
        q: Solution per point (n1, n2, nq).
    """

    frame: str
    axes: tuple[str, str]
    fixed: tuple[str, float]
    first: np.ndarray
    second: np.ndarray
    points: np.ndarray
    success: np.ndarray
    position_error: np.ndarray
    manipulability: np.ndarray
    iterations: np.ndarray
    q: np.ndarray

    @property
    def success_rate(self) -> float:
        """Fraction of the grid reached."""
        return float(self.success.mean())

    def save(self, path: str | Path) -> None:
        """Write the map to an ``.npz`` file (arrays by their attribute names)."""
        np.savez(
            path,
            frame=self.frame,
            axes=np.array(self.axes),
            fixed_axis=self.fixed[0],
            fixed_value=self.fixed[1],
            first=self.first,
            second=self.second,
            points=self.points,
            success=self.success,
            position_error=self.position_error,
            manipulability=self.manipulability,
            iterations=self.iterations,
            q=self.q,
        )

    def plot(self, path: str | Path) -> None:
        """Two panels: success per point, and manipulability where IK converged."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, (ax_ok, ax_m) = plt.subplots(1, 2, figsize=(11, 4.5), constrained_layout=True)

        def edges(values: np.ndarray) -> tuple[float, float]:
            half = (values[-1] - values[0]) / (2 * (values.size - 1)) if values.size > 1 else 0.5
            return values[0] - half, values[-1] + half  # cells centred on the grid points

        extent = (*edges(self.first), *edges(self.second))
        # imshow wants rows = second axis, columns = first axis.
        ax_ok.imshow(
            self.success.T.astype(float), origin="lower", extent=extent, cmap="RdYlGn",
            vmin=0.0, vmax=1.0, aspect="equal", interpolation="nearest",
        )  # fmt: skip
        ax_ok.set_title(f"{self.frame}: reached {100 * self.success_rate:.1f} % (green)")
        shown = np.where(self.success, self.manipulability, np.nan)
        image = ax_m.imshow(
            shown.T, origin="lower", extent=extent, cmap="viridis", aspect="equal",
            interpolation="nearest",
        )  # fmt: skip
        fig.colorbar(image, ax=ax_m, label="manipulability √det(J Jᵀ)")
        ax_m.set_title("manipulability where reached")
        for ax in (ax_ok, ax_m):
            ax.set_xlabel(f"{self.axes[0]} (m)")
            ax.set_ylabel(f"{self.axes[1]} (m)")
        fig.suptitle(f"slice {self.fixed[0]} = {self.fixed[1]:.3f} m")
        fig.savefig(path, dpi=110)
        plt.close(fig)


def moving_axes(robot: Robot, frame: str, samples: int = 4) -> np.ndarray:
    """World axes (bool, 3) along which ``frame`` moves at some configuration.

    Checked at ``q0`` and at a few fixed draws within the limits: a planar chain never
    moves along z, and that row would make every determinant zero. A row that is zero
    at one configuration only (a stretched arm's) is kept: that is a singularity.
    """
    from .sampling import sample_configuration

    rng = np.random.default_rng(0)
    cfg = Configuration(robot)
    moving = np.zeros(3, dtype=bool)
    for k in range(samples + 1):
        if k:
            cfg.update(sample_configuration(robot, rng))
        J = cfg.get_frame_jacobian(frame, pin.LOCAL_WORLD_ALIGNED)[:3]
        moving |= np.linalg.norm(J, axis=1) > 1e-9
    return moving


def translational_manipulability(
    cfg: Configuration, frame: str, axes: np.ndarray, constraints: Sequence[BaseTask] = ()
) -> float:
    """√det(J N Jᵀ) of the frame's translational Jacobian (world axes, rows ``axes``).

    ``N`` projects onto the motions the hard ``constraints`` allow (their Jacobians' null
    space; identity without constraints): with both soles held, a humanoid's hand cannot
    use the free-flyer's six directions on their own.
    """
    J = cfg.get_frame_jacobian(frame, pin.LOCAL_WORLD_ALIGNED)[:3][axes]
    if J.shape[0] == 0:
        return 0.0
    rows = [c.compute_jacobian(cfg) for c in constraints if isinstance(c, Task)]
    if rows:
        J = J @ nullspace_projector(np.vstack(rows))
    return float(np.sqrt(max(np.linalg.det(J @ J.T), 0.0)))


def reachability_map(
    robot: Robot,
    stack: Stack,
    task: FrameTask,
    grid: Sequence[GridAxis],
    at: float | None = None,
    *,
    constraints: Sequence[BaseTask] = (),
    q_init: Any = None,
    **batch_options: Any,
) -> ReachMap:
    """Solve IK to every point of a two-axis grid with :func:`taskqp.ik.solve_batch`.

    Args:
        robot: The robot.
        stack: The stack; ``task`` (a frame task in it) gets each grid point as its
            target position, keeping its target orientation (set one first, or give the
            task ``orientation_cost=0`` to leave it free).
        task: The reaching frame task.
        grid: Two :class:`GridAxis`, on two different world axes.
        at: Coordinate of the third axis (m); default the frame's at ``q_init``.
        constraints: Hard constraints of every solve.
        q_init: Start of every solve (default the robot's ``q0``).
        **batch_options: Passed to :func:`solve_batch` (``workers``, ``engine``,
            ``address``, ``seed``, ``progress``, ``max_iterations``...).
    """
    if len(grid) != 2 or grid[0].name == grid[1].name:
        raise InvalidInputError("a reachability slice spans two different axes, e.g. x and z")
    cfg = Configuration(robot, q_init)
    start = cfg.get_transform_frame_to_world(task.frame)  # FrameNotFoundError if unknown
    rotation = (task.target if task.target is not None else start).rotation
    fixed_name = next(a for a in AXES if a not in (grid[0].name, grid[1].name))
    fixed_value = float(start.translation[AXES.index(fixed_name)] if at is None else at)
    first, second = grid[0].values, grid[1].values
    points = _slice_points(grid, fixed_name, fixed_value)
    poses = [pin.SE3(rotation, p) for p in points.reshape(-1, 3)]
    batch = solve_batch(
        robot, stack, poses, task=task.name, constraints=constraints, q_init=q_init,
        **batch_options,
    )  # fmt: skip
    shape = (first.size, second.size)
    err, manip = _reached(robot, task.frame, batch, poses, constraints)
    return ReachMap(
        frame=task.frame,
        axes=(grid[0].name, grid[1].name),
        fixed=(fixed_name, fixed_value),
        first=first,
        second=second,
        points=points,
        success=batch.success.reshape(shape),
        position_error=err.reshape(shape),
        manipulability=manip.reshape(shape),
        iterations=batch.iterations.reshape(shape),
        q=batch.q.reshape(*shape, robot.nq),
    )


def _slice_points(grid: Sequence[GridAxis], fixed_name: str, fixed_value: float) -> np.ndarray:
    """``(n_first, n_second, 3)`` world points (m) of the slice, the third axis at a value."""
    i0, i1, i2 = (AXES.index(grid[0].name), AXES.index(grid[1].name), AXES.index(fixed_name))
    first, second = grid[0].values, grid[1].values
    points = np.zeros((first.size, second.size, 3))
    points[..., i0] = first[:, None]
    points[..., i1] = second[None, :]
    points[..., i2] = fixed_value
    return points


def _reached(
    robot: Robot,
    frame: str,
    batch: BatchResult,
    poses: Sequence[pin.SE3],
    constraints: Sequence[BaseTask],
) -> tuple[np.ndarray, np.ndarray]:
    """Per point: how far the frame ended from it (m), and the manipulability where reached."""
    err = np.zeros(len(poses))
    manip = np.full(len(poses), np.nan)
    cfg = Configuration(robot)
    axes = moving_axes(robot, frame)
    for k, res in enumerate(batch):
        cfg.update(res.q)
        err[k] = np.linalg.norm(
            cfg.get_transform_frame_to_world(frame).translation - poses[k].translation
        )
        if res.success:
            manip[k] = translational_manipulability(cfg, frame, axes, constraints)
    return err, manip


@dataclass
class ReachSetup:
    """What ``taskqp reach`` solves: a robot, a stack with its reaching task, and options."""

    robot: Robot
    stack: Stack
    task: FrameTask
    constraints: list[BaseTask]
    q_init: np.ndarray | None
    options: dict[str, Any]
    source: str


def reach_setup(ref: str, frame: str, keep_orientation: bool = False) -> ReachSetup:
    """The reaching problem of a scenario (file or built-in name) or of a robot name.

    A scenario keeps its stack, constraints and limits; its frame task on ``frame``
    reaches, the levels down to that task's are the goals, and every goal steps with
    gain 1. A robot name
    (an example-robot-data name, or ``planar`` / ``planar:N``) gets a one-task stack.
    Without ``keep_orientation`` the orientation is left free. Floating-base robots
    restart near their start (``restart_spread=0.2``): far draws would lift their feet.
    """
    from ..scenario import builtin_scenarios

    if Path(ref).exists() or ref in builtin_scenarios():
        setup = _scenario_setup(ref, frame, keep_orientation)
    else:
        setup = _robot_setup(ref, frame, keep_orientation)
    if setup.robot.has_floating_base:
        setup.options["restart_spread"] = 0.2
    return setup


def _scenario_setup(ref: str, frame: str, keep_orientation: bool) -> ReachSetup:
    """A scenario's stack, its frame task on ``frame`` reaching, every goal at gain 1."""
    from ..scenario import load_scenario

    scenario = load_scenario(ref)
    stack = scenario.stack
    found = [
        (lv.index, t)
        for lv in stack.levels
        for t in lv.tasks
        if isinstance(t, FrameTask) and t.frame == frame
    ]
    if not found:
        frames = sorted({t.frame for t in stack.tasks if isinstance(t, FrameTask)})
        raise InvalidInputError(
            f"scenario {scenario.name!r} has no frame task on {frame!r}; its frame tasks: "
            f"{', '.join(map(repr, frames)) or 'none'}"
        )
    level, task = found[0]
    # Every goal steps dead-beat: a scenario's tracking gains (0.05 on Talos' other
    # hand) would take a hundred iterations to close a disturbance.
    for goal in [*scenario.constraints, *(t for lv in stack.levels[:level] for t in lv.tasks)]:
        if isinstance(goal, ComBoxTask):
            goal.gain = 1.0
        elif isinstance(goal, Task) and not isinstance(goal, REGULARISERS):
            goal.set_gain(1.0)
    if not keep_orientation:
        task.set_orientation_cost(0.0)
    options: dict[str, Any] = {"levels": level, "limits": list(scenario.limits)}
    return ReachSetup(
        scenario.robot, stack, task, list(scenario.constraints), scenario.q_init, options,
        f"scenario {scenario.name}",
    )  # fmt: skip


def _robot_setup(ref: str, frame: str, keep_orientation: bool) -> ReachSetup:
    """A robot by name (example-robot-data, ``planar`` or ``planar:N``) with one frame task."""
    if ref == "planar" or ref.startswith("planar:"):
        n = int(ref.partition(":")[2] or 3)
        robot = Robot.planar(n_links=n, link_length=1.0 / n)
    else:
        robot = Robot.from_example(ref)  # RobotNotFoundError lists the names
    Configuration(robot).frame_id(frame)  # FrameNotFoundError with the nearest names
    task = FrameTask(frame, orientation_cost=1.0 if keep_orientation else 0.0, name=frame)
    return ReachSetup(robot, Stack([[task]]), task, [], None, {}, f"robot {robot.name}")
