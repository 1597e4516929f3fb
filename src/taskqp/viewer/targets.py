"""What the viewer draws beside the robot: the tasks' targets and the obstacles.

A frame task's target is a small triad, a CoM target a sphere, a CoM box a
translucent box, the robot's CoM a sphere when the scenario has a CoM task,
and the obstacles of collision-avoidance tasks their own shapes. All of them
are recomputed by calling the scenario's ``update(t, cfg)`` at each recorded
configuration, which sets targets (and moves obstacles) as functions of time
(as :mod:`taskqp.scenario` requires), so a recording stores none of them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from ..collision.obstacles import Box, Capsule, ConvexMesh, Cylinder, HalfSpace, Obstacle, Sphere
from ..configuration import Configuration
from ..exceptions import UnsupportedError
from ..scenario import RunResult, Scenario
from ..tasks import CollisionAvoidanceTask, ComBoxTask, ComTask, FrameTask

#: Length of a target triad's axes (m).
TRIAD_SCALE = 0.08
#: Radius of the CoM spheres (m).
COM_RADIUS = 0.025
#: Meshcat node under which the targets are drawn.
TARGETS_NODE = "targets"
#: Side of the square drawn for a half-space (m): a plane has no edge to show.
HALFSPACE_SIDE = 3.0


@dataclass
class TargetTracks:
    """Where each target was at the sampled frames (world frame, m).

    Attributes:
        frames: Task name → target poses (K, 4, 4) of a frame task.
        points: Task name → CoM targets (K, 3).
        boxes: Task name → CoM boxes (K, 2, 3): lower then upper corner.
        com: The robot's CoM (K, 3) when the scenario has a CoM task or box, else None.
        obstacles: Obstacle name → ``(obstacle, poses (K, 4, 4))``: the obstacles of
            the scenario's collision-avoidance tasks, where ``update`` put them.
    """

    frames: dict[str, np.ndarray] = field(default_factory=dict)
    points: dict[str, np.ndarray] = field(default_factory=dict)
    boxes: dict[str, np.ndarray] = field(default_factory=dict)
    com: np.ndarray | None = None
    obstacles: dict[str, tuple[Obstacle, np.ndarray]] = field(default_factory=dict)

    @property
    def names(self) -> list[str]:
        """Every drawn target's and obstacle's name."""
        return [*self.frames, *self.points, *self.boxes, *self.obstacles]


def target_tracks(scenario: Scenario, result: RunResult, idx: np.ndarray) -> TargetTracks:
    """Replay ``scenario.update`` at the recorded configurations ``result.q[idx]``.

    Frame tasks without a target, and targets that are not finite, are left out.
    """
    tasks = [*scenario.constraints, *(t for level in scenario.stack for t in level.tasks)]
    cfg = Configuration(scenario.robot, result.q[0])
    tracks = TargetTracks()
    has_com = any(isinstance(t, ComTask | ComBoxTask) for t in tasks)
    com: list[np.ndarray] = []
    raw: dict[tuple[str, str], list[np.ndarray]] = {}
    obstacles = {
        o.name: o for t in tasks if isinstance(t, CollisionAvoidanceTask) for o in t.obstacles
    }
    moves: dict[str, list[np.ndarray]] = {name: [] for name in obstacles}
    for k in idx:
        cfg.update(result.q[k])
        if scenario.update is not None:
            scenario.update(float(k) * result.dt, cfg)
        for task in tasks:
            if isinstance(task, FrameTask) and task.target is not None:
                raw.setdefault(("frame", task.name), []).append(task.target.homogeneous.copy())
            elif isinstance(task, ComTask) and task.target is not None:
                raw.setdefault(("point", task.name), []).append(np.array(task.target, float))
            elif isinstance(task, ComBoxTask):
                box = np.array([task.lower, task.upper], dtype=float)
                raw.setdefault(("box", task.name), []).append(box)
        if has_com:
            com.append(cfg.get_com_in_world().copy())
        for name, obstacle in obstacles.items():
            moves[name].append(obstacle.pose.homogeneous.copy())
    for (kind, name), values in raw.items():
        array = np.array(values)
        if len(values) != len(idx) or not np.all(np.isfinite(array)):
            continue  # a target set only part of the time, or an unbounded box side
        {"frame": tracks.frames, "point": tracks.points, "box": tracks.boxes}[kind][name] = array
    tracks.com = np.array(com) if has_com else None
    tracks.obstacles = {name: (obstacles[name], np.array(moves[name])) for name in obstacles}
    return tracks


def draw_targets(vis: Any, g: Any, tracks: TargetTracks) -> list[str]:
    """Create the target objects (their motion comes with the animation); return their paths."""
    paths = []
    for name in tracks.frames:
        path = f"{TARGETS_NODE}/frame/{name}"
        vis[path].set_object(g.triad(TRIAD_SCALE))
        paths.append(path)
    for name in tracks.points:
        path = f"{TARGETS_NODE}/com_target/{name}"
        material = g.MeshLambertMaterial(color=0xD62728, opacity=0.8)
        vis[path].set_object(g.Sphere(COM_RADIUS), material)
        paths.append(path)
    for name in tracks.boxes:
        path = f"{TARGETS_NODE}/box/{name}"
        # a unit cube scaled to the box each frame (a box may be moved during a run)
        material = g.MeshLambertMaterial(color=0x2CA02C, opacity=0.3)
        vis[path].set_object(g.Box([1.0, 1.0, 1.0]), material)
        paths.append(path)
    if tracks.com is not None:
        path = f"{TARGETS_NODE}/com"
        vis[path].set_object(g.Sphere(COM_RADIUS), g.MeshLambertMaterial(color=0xFFB000))
        paths.append(path)
    for name, (obstacle, _) in tracks.obstacles.items():
        path = f"{TARGETS_NODE}/obstacle/{name}"
        material = g.MeshLambertMaterial(color=0x8C564B, opacity=0.5)
        # The parent node follows the obstacle's pose; each part sits at its place in
        # the obstacle's own axes (meshcat's cylinders run along y, coal's along z).
        for k, (shape, local) in enumerate(obstacle_parts(g, obstacle)):
            vis[f"{path}/part{k}"].set_object(shape, material)
            vis[f"{path}/part{k}"].set_transform(local)
        paths.append(path)
    return paths


_Z_TO_Y = pin.SE3(pin.utils.rotate("x", np.pi / 2), np.zeros(3)).homogeneous


def obstacle_parts(g: Any, obstacle: Obstacle) -> list[tuple[Any, np.ndarray]]:
    """Meshcat shapes that draw ``obstacle``, each with its 4x4 pose in the obstacle's axes."""
    if isinstance(obstacle, Sphere):
        return [(g.Sphere(obstacle.radius), np.eye(4))]
    if isinstance(obstacle, Box):
        return [(g.Box(list(obstacle.size)), np.eye(4))]
    if isinstance(obstacle, Cylinder):
        return [(g.Cylinder(obstacle.length, obstacle.radius), _Z_TO_Y)]
    if isinstance(obstacle, Capsule):
        ends = [translation(np.array([0.0, 0.0, z * obstacle.length / 2])) for z in (-1, 1)]
        body = (g.Cylinder(obstacle.length, obstacle.radius), _Z_TO_Y)
        return [body, *((g.Sphere(obstacle.radius), end) for end in ends)]
    if isinstance(obstacle, HalfSpace):
        # A thin square on the plane n·x = offset, its thickness on the solid side.
        thickness = 1e-3
        z = obstacle.normal
        x = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
        x /= np.linalg.norm(x)
        local = np.eye(4)
        local[:3, :3] = np.column_stack([x, np.cross(z, x), z])
        local[:3, 3] = (obstacle.offset - thickness / 2) * z
        return [(g.Box([HALFSPACE_SIDE, HALFSPACE_SIDE, thickness]), local)]
    if isinstance(obstacle, ConvexMesh):
        from scipy.spatial import ConvexHull

        hull = ConvexHull(obstacle.vertices)
        return [(g.TriangularMeshGeometry(obstacle.vertices, hull.simplices), np.eye(4))]
    raise UnsupportedError(f"the viewer cannot draw obstacle {obstacle.name!r}")


def translation(p: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = p
    return T
