"""Replay a recorded run in the browser with Pinocchio's Meshcat visualizer (extra ``viewer``).

Why Meshcat: Pinocchio ships the integration (``pinocchio.visualize.MeshcatVisualizer``)
that places every geometry from the same model taskqp already uses, the
``meshcat`` package is small and pure Python, and it is what users of
Pinocchio, Pink and Crocoddyl already run. Viser has the nicer interface but
pulls in a much larger dependency tree for the same replay.

The whole recording is sent once as a Meshcat *animation*: the server keeps it,
so a browser that connects late still gets it, and the page's "Animations"
panel gives play / pause / reset, a time slider and a speed factor. The
replay loops until the command is stopped (Ctrl-C).

The robot is rebuilt from the recording's scenario (its file or built-in
name), so no model is stored in the recording. Geometry: the URDF's visual
meshes for example-robot-data models when they load, otherwise a stick figure
made from the kinematic tree alone (a capsule per link), which works for any
model, including the planar chains built in code.

Targets and obstacles are drawn beside the robot (:mod:`taskqp.viewer.targets`).

``meshcat`` is imported only when a browser replay is asked for: ``import
taskqp`` and ``replay(..., dry_run=True)`` never need it.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..exceptions import ScenarioError, UnsupportedError
from ..robot import EXAMPLE_ROBOTS, Robot, example_robot_data_dir
from ..scenario import RunResult, Scenario, load_scenario
from ..scenario.recording import load_recording
from .targets import (
    TARGETS_NODE,
    TargetTracks,
    draw_targets,
    obstacle_parts,
    target_tracks,
    translation,
)

#: Radius of the stick figure's links (m).
STICK_RADIUS = 0.02
#: The animation is sampled at most this often (frames per second of replay time).
MAX_FPS = 50.0
#: ... and holds at most this many frames (long runs are sampled more sparsely).
MAX_FRAMES = 1500
#: Meshcat node under which the robot's geometry is loaded.
ROOT_NODE = "taskqp"


def stick_figure(model: pin.Model, radius: float = STICK_RADIUS) -> pin.GeometryModel:
    """A capsule from each joint to each child joint and each frame on it (kinematics only)."""
    import coal

    geom = pin.GeometryModel()
    segments: list[tuple[int, np.ndarray, str]] = []
    for j in range(1, model.njoints):
        parent = int(model.parents[j])
        if parent > 0:
            segments.append((parent, model.jointPlacements[j].translation, f"link_{j}"))
    for f in model.frames:
        if f.type in (pin.FrameType.OP_FRAME, pin.FrameType.BODY) and f.parentJoint > 0:
            segments.append((int(f.parentJoint), f.placement.translation, f"frame_{f.name}"))
    for parent, end, name in segments:
        length = float(np.linalg.norm(end))
        if length < 1e-6:
            continue
        axis = end / length
        # coal's capsule lies along its local z: rotate z onto the segment, centre it midway
        rotation = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), axis).matrix()
        placement = pin.SE3(rotation, 0.5 * end)
        obj = pin.GeometryObject(name, parent, placement, coal.Capsule(radius, length))
        obj.meshColor = np.array([0.2, 0.45, 0.8, 1.0])
        geom.addGeometryObject(obj)
    return geom


def visual_geometry(robot: Robot) -> pin.GeometryModel:
    """The URDF's visual meshes for example robots, else (or if they fail) a stick figure."""
    spec = EXAMPLE_ROBOTS.get(robot.name)
    if spec is not None:
        try:
            root = example_robot_data_dir()
            return pin.buildGeomFromUrdf(
                robot.model,
                str(root / spec.urdf),
                pin.GeometryType.VISUAL,
                # URDFs say package://<pkg>/... or package://example-robot-data/robots/<pkg>/...
                package_dirs=[str(root), str(root.parent.parent)],
            )
        except Exception:  # meshes are a nicety; the stick figure always works
            pass
    return stick_figure(robot.model)


def _scenario_of(result: RunResult) -> Scenario:
    if not result.source:
        raise ScenarioError(
            f"the recording of {result.scenario!r} does not say which scenario it came from; "
            "record it with `taskqp run SCENARIO --record FILE.npz`"
        )
    scenario = load_scenario(result.source)
    if scenario.robot.nq != result.q.shape[1]:
        raise ScenarioError(
            f"scenario {result.source!r} now builds a robot with nq={scenario.robot.nq}, but "
            f"the recording has nq={result.q.shape[1]}; record the run again"
        )
    return scenario


def check_replay(result: RunResult, robot: Robot, geometry: pin.GeometryModel) -> int:
    """Place every geometry at every recorded q, as a display would; return the frame count.

    Raises:
        ScenarioError: a configuration gives non-finite placements.
    """
    data = robot.model.createData()
    gdata = geometry.createData()
    for k, q in enumerate(result.q):
        pin.forwardKinematics(robot.model, data, q)
        pin.updateGeometryPlacements(robot.model, data, geometry, gdata)
        for placement in gdata.oMg:
            if not np.all(np.isfinite(placement.homogeneous)):
                raise ScenarioError(f"frame {k} of the recording gives non-finite placements")
    return int(result.q.shape[0])


def sample_frames(n_samples: int, dt: float) -> np.ndarray:
    """Indices of the recorded configurations the animation shows (first and last included).

    A recording at 200 Hz is shown at most :data:`MAX_FPS` frames per second
    and :data:`MAX_FRAMES` frames in all; the browser interpolates in between.
    """
    stride = max(1, int(np.ceil(1.0 / (MAX_FPS * dt))), int(np.ceil(n_samples / MAX_FRAMES)))
    idx = np.arange(0, n_samples, stride)
    if idx[-1] != n_samples - 1:
        idx = np.append(idx, n_samples - 1)
    return idx


@dataclass
class ReplayScene:
    """What :func:`show` put in the viewer.

    Attributes:
        url: Address of the page (open it in a browser).
        viewer: The ``meshcat.Visualizer`` the scene was drawn in.
        frames: Number of recorded configurations.
        shown: Number of animation frames sent (sampled from ``frames``).
        duration: Length of one pass of the replay (s, at the chosen speed).
        robot_nodes: Meshcat paths of the robot's geometries, e.g. ``"taskqp/visuals/link_2"``.
        target_nodes: Meshcat paths of the drawn targets.
    """

    url: str
    viewer: Any
    frames: int
    shown: int
    duration: float
    robot_nodes: list[str]
    target_nodes: list[str]


def _meshcat() -> tuple[Any, Any, Any]:
    try:
        import meshcat
        import meshcat.animation
        import meshcat.geometry
        from pinocchio.visualize import MeshcatVisualizer
    except ImportError as exc:
        raise UnsupportedError(
            "the viewer needs meshcat: `pip install 'taskqp[viewer]'` (or `pip install meshcat`)"
        ) from exc
    return meshcat, MeshcatVisualizer, meshcat.geometry


def show(
    recording: str | Path | RunResult,
    speed: float = 1.0,
    viewer: Any = None,
    sticks: bool = False,
    targets: bool = True,
) -> ReplayScene:
    """Draw a recording in Meshcat as a looping animation and return at once.

    The Meshcat server keeps serving the scene for as long as this process
    runs (or ``viewer`` lives); :func:`replay` waits for Ctrl-C.

    Args:
        recording: A ``.npz`` written by ``--record`` /
            :func:`~taskqp.scenario.recording.save_recording`, or a
            :class:`~taskqp.scenario.RunResult`.
        speed: Playback speed (1 = real time); the page's "timeScale" changes it too.
        viewer: An existing ``meshcat.Visualizer`` to draw in (default: start a server).
        sticks: Draw the stick figure even when the URDF's meshes are available
            (lighter; Collada meshes may render slowly or not at all in some browsers).
        targets: Draw the tasks' targets (frames, CoM target and box, the CoM) and
            the obstacles of collision-avoidance tasks.

    Raises:
        UnsupportedError: meshcat is not installed, or ``speed`` is not positive.
        ScenarioError: the recording's scenario cannot be rebuilt.
    """
    if not speed > 0:
        raise UnsupportedError(f"speed must be > 0, got {speed}")
    result = recording if isinstance(recording, RunResult) else load_recording(recording)
    scenario = _scenario_of(result)
    robot = scenario.robot
    geometry = stick_figure(robot.model) if sticks else visual_geometry(robot)
    _, MeshcatVisualizer, g = _meshcat()

    viz = MeshcatVisualizer(robot.model, geometry, geometry)
    viz.initViewer(viewer=viewer, open=False)
    viz.loadViewerModel(rootNodeName=ROOT_NODE)
    viz.display(result.q[0])  # sets each mesh's scale, which the animation keeps

    idx = sample_frames(result.q.shape[0], result.dt)
    tracks = _target_tracks(scenario, result, idx) if targets else TargetTracks()
    target_nodes = draw_targets(viz.viewer, g, tracks)
    robot_nodes = [
        viz.getViewerNodeName(o, pin.GeometryType.VISUAL) for o in geometry.geometryObjects
    ]
    anim = _animation(viz.viewer, robot.model, geometry, robot_nodes, result, idx, tracks, speed)
    # an infinite repetition count: three.js loops the clip until paused
    viz.viewer.set_animation(anim, play=True, repetitions=float("inf"))
    duration = float(idx[-1] - idx[0]) * result.dt / speed
    return ReplayScene(
        url=viz.viewer.url(),
        viewer=viz.viewer,
        frames=int(result.q.shape[0]),
        shown=int(idx.size),
        duration=duration,
        robot_nodes=robot_nodes,
        target_nodes=target_nodes,
    )


def _target_tracks(scenario: Scenario, result: RunResult, idx: np.ndarray) -> TargetTracks:
    """The targets' tracks, or none (with a warning) when they cannot be worked out."""
    try:
        return target_tracks(scenario, result, idx)
    except Exception as exc:  # targets are a nicety; the robot still replays
        warnings.warn(f"targets not drawn: {type(exc).__name__}: {exc}", stacklevel=3)
        return TargetTracks()


def _animation(
    viewer: Any,
    model: pin.Model,
    geometry: pin.GeometryModel,
    robot_nodes: list[str],
    result: RunResult,
    idx: np.ndarray,
    tracks: TargetTracks,
    speed: float,
) -> Any:
    """The clip of the sampled configurations ``idx``: the robot's shapes and the targets."""
    import meshcat.animation

    seconds_per_frame = float(idx[1] - idx[0]) * result.dt if idx.size > 1 else result.dt
    anim = meshcat.animation.Animation(default_framerate=speed / seconds_per_frame)
    data, gdata = model.createData(), geometry.createData()
    stride = int(idx[1] - idx[0]) if idx.size > 1 else 1
    for i, k in enumerate(idx):
        # in units of the stride: the last sample may sit closer to the one before it
        frame_no = float(k - idx[0]) / stride
        pin.forwardKinematics(model, data, result.q[k])
        pin.updateGeometryPlacements(model, data, geometry, gdata)
        with anim.at_frame(viewer, frame_no) as frame:
            for node, placement in zip(robot_nodes, gdata.oMg, strict=True):
                frame[node].set_transform(placement.homogeneous)
            _place_targets(frame, tracks, i)
    return anim


def _place_targets(frame: Any, tracks: TargetTracks, i: int) -> None:
    """The targets of sample ``i`` into one animation frame."""
    for name, poses in tracks.frames.items():
        frame[f"{TARGETS_NODE}/frame/{name}"].set_transform(poses[i])
    for name, points in tracks.points.items():
        frame[f"{TARGETS_NODE}/com_target/{name}"].set_transform(translation(points[i]))
    for name, boxes in tracks.boxes.items():
        node = frame[f"{TARGETS_NODE}/box/{name}"]
        lower, upper = boxes[i]
        node.set_transform(translation(0.5 * (lower + upper)))
        node.set_property("scale", "vector3", list(np.maximum(upper - lower, 1e-4)))
    if tracks.com is not None:
        frame[f"{TARGETS_NODE}/com"].set_transform(translation(tracks.com[i]))
    for name, (_, poses) in tracks.obstacles.items():
        frame[f"{TARGETS_NODE}/obstacle/{name}"].set_transform(poses[i])


def replay(
    recording: str | Path | RunResult,
    dry_run: bool = False,
    speed: float = 1.0,
    viewer: Any = None,
    sticks: bool = False,
    wait: bool = True,
) -> int:
    """Replay a recording in the browser until Ctrl-C; return the number of frames.

    Args:
        recording: A ``.npz`` written by ``--record`` /
            :func:`~taskqp.scenario.recording.save_recording`, or a
            :class:`~taskqp.scenario.RunResult`.
        dry_run: Rebuild the robot, its geometry and the targets and place them at
            every frame, without meshcat or a browser.
        speed: Playback speed (1 = real time).
        viewer: An existing ``meshcat.Visualizer`` to draw in (default: start one).
        sticks: Draw the stick figure even when the URDF's meshes are available.
        wait: Block until Ctrl-C (the server stops with this process). False
            returns once the scene is sent (see :func:`show` for the scene itself).

    Raises:
        UnsupportedError: meshcat is not installed (``pip install 'taskqp[viewer]'``).
    """
    if dry_run:
        result = recording if isinstance(recording, RunResult) else load_recording(recording)
        scenario = _scenario_of(result)
        geometry = stick_figure(scenario.robot.model) if sticks else visual_geometry(scenario.robot)
        target_tracks(scenario, result, sample_frames(result.q.shape[0], result.dt))
        return check_replay(result, scenario.robot, geometry)
    scene = show(recording, speed=speed, viewer=viewer, sticks=sticks)
    print(
        f"meshcat is serving the replay at {scene.url}: {scene.duration:.1f} s, looping; "
        "play/pause and the time slider are under 'Animations' (Ctrl-C to stop)",
        flush=True,
    )
    if wait:
        try:
            while True:
                time.sleep(3600.0)
        except KeyboardInterrupt:
            print("viewer stopped", flush=True)
    return scene.frames


__all__ = [
    "ReplayScene",
    "TargetTracks",
    "check_replay",
    "obstacle_parts",
    "replay",
    "sample_frames",
    "show",
    "stick_figure",
    "target_tracks",
    "visual_geometry",
]
