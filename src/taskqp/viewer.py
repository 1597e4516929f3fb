"""Replay a recorded run in the browser with Pinocchio's Meshcat visualizer (extra ``viewer``).

Why Meshcat: Pinocchio ships the integration (``pinocchio.visualize.MeshcatVisualizer``)
that places every geometry from the same model taskqp already uses, and the
``meshcat`` package is small and pure Python. Viser has the nicer interface
but pulls in a much larger dependency tree for the same replay.

The robot is rebuilt from the recording's scenario (its file or built-in
name), so no model is stored in the recording. Geometry: the URDF's visual
meshes for example-robot-data models when they load, otherwise a stick figure
made from the kinematic tree alone (a capsule per link), which works for any
model, including the planar chains built in code.

``meshcat`` is imported only when a browser replay is asked for: ``import
taskqp`` and ``replay(..., dry_run=True)`` never need it.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from .exceptions import ScenarioError, UnsupportedError
from .recording import load_recording
from .robot import EXAMPLE_ROBOTS, Robot, example_robot_data_dir
from .scenario import RunResult, load_scenario

#: Radius of the stick figure's links (m).
STICK_RADIUS = 0.02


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


def _robot_of(result: RunResult) -> Robot:
    if not result.source:
        raise ScenarioError(
            f"the recording of {result.scenario!r} does not say which scenario it came from; "
            "record it with `taskqp run SCENARIO --record FILE.npz`"
        )
    robot = load_scenario(result.source).robot
    if robot.nq != result.q.shape[1]:
        raise ScenarioError(
            f"scenario {result.source!r} now builds a robot with nq={robot.nq}, but the "
            f"recording has nq={result.q.shape[1]}; record the run again"
        )
    return robot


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


def replay(
    recording: str | Path | RunResult,
    dry_run: bool = False,
    speed: float = 1.0,
    viewer: Any = None,
    sticks: bool = False,
) -> int:
    """Replay a recording; return the number of frames shown (or checked).

    Args:
        recording: A ``.npz`` written by ``--record`` / :func:`~taskqp.recording.save_recording`,
            or a :class:`~taskqp.scenario.RunResult`.
        dry_run: Rebuild the robot and its geometry and place it at every frame,
            without meshcat or a browser.
        speed: Playback speed (1 = real time).
        viewer: An existing ``meshcat.Visualizer`` to draw in (default: start one).
        sticks: Draw the stick figure even when the URDF's meshes are available
            (lighter; Collada meshes may render slowly or not at all in some browsers).

    Raises:
        UnsupportedError: meshcat is not installed (``pip install 'taskqp[viewer]'``).
    """
    result = recording if isinstance(recording, RunResult) else load_recording(recording)
    robot = _robot_of(result)
    geometry = stick_figure(robot.model) if sticks else visual_geometry(robot)
    if dry_run:
        return check_replay(result, robot, geometry)
    if speed <= 0:
        raise UnsupportedError(f"speed must be > 0, got {speed}")
    try:
        import meshcat  # noqa: F401
        from pinocchio.visualize import MeshcatVisualizer
    except ImportError as exc:
        raise UnsupportedError(
            "the viewer needs meshcat: `pip install 'taskqp[viewer]'` (or `pip install meshcat`)"
        ) from exc
    viz = MeshcatVisualizer(robot.model, geometry, geometry)
    viz.initViewer(viewer=viewer, open=False)
    viz.loadViewerModel(rootNodeName="taskqp")
    print(f"meshcat is serving the replay at {viz.viewer.url()} (Ctrl-C to stop)")
    period = result.dt / speed
    for q in result.q:
        start = time.perf_counter()
        viz.display(q)
        time.sleep(max(0.0, period - (time.perf_counter() - start)))
    return int(result.q.shape[0])
