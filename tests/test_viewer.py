"""The viewer replays a recording headless (no meshcat, no browser), and is optional."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import taskqp as tq
from taskqp.cli import main
from taskqp.exceptions import ScenarioError
from taskqp.scenario import load_scenario, run_scenario
from taskqp.scenario.recording import save_recording
from taskqp.viewer import check_replay, replay, stick_figure


def test_import_taskqp_does_not_import_meshcat():
    code = "import sys, taskqp, taskqp.cli, taskqp.viewer; print('meshcat' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_dry_run_replays_every_frame(tmp_path):
    result = run_scenario(load_scenario(), "nullspace", steps=15)
    path = save_recording(result, tmp_path / "run.npz")
    assert replay(path, dry_run=True) == 16
    assert main(["view", str(path), "--dry-run"]) == 0


def test_stick_figure_follows_the_kinematics():
    robot = tq.Robot.planar(n_links=3, link_length=0.5)
    geom = stick_figure(robot.model)
    assert geom.ngeoms == 3  # two joint-to-joint links and the last link to the tip frame
    model, data, gdata = robot.model, robot.model.createData(), geom.createData()
    q = np.array([0.3, -0.4, 0.2])
    pin.forwardKinematics(model, data, q)
    pin.updateGeometryPlacements(model, data, geom, gdata)
    # the last capsule's centre is midway between joint 3 and the tip
    pin.framesForwardKinematics(model, data, q)
    tip = data.oMf[model.getFrameId("end_effector")].translation
    j3 = data.oMi[3].translation
    centres = [g.translation for g in gdata.oMg]
    assert any(np.allclose(c, 0.5 * (tip + j3), atol=1e-12) for c in centres)


def test_replay_rejects_a_recording_of_another_robot(tmp_path):
    result = run_scenario(load_scenario(), "nullspace", steps=3)
    result.q = np.zeros((4, 7))
    with pytest.raises(ScenarioError, match="nq"):
        replay(result, dry_run=True)


def test_check_replay_catches_non_finite_frames():
    scenario = load_scenario()
    result = run_scenario(scenario, "nullspace", steps=3)
    result.q[2, 0] = np.inf
    with pytest.raises(ScenarioError, match="frame 2"):
        check_replay(result, scenario.robot, stick_figure(scenario.robot.model))


def test_browser_replay_without_meshcat_says_how_to_install(tmp_path, monkeypatch, capsys):
    result = run_scenario(load_scenario(), "nullspace", steps=2)
    path = save_recording(result, tmp_path / "run.npz")
    monkeypatch.setitem(sys.modules, "meshcat", None)  # import meshcat -> ImportError
    with pytest.raises(tq.exceptions.UnsupportedError, match=r"taskqp\[viewer\]"):
        replay(path)
    assert main(["view", str(path)]) == 2
    assert "pip install" in capsys.readouterr().err


def test_sticks_option_replays_the_stick_figure_of_an_example_robot(tmp_path):
    scenario = load_scenario(Path(__file__).resolve().parents[1] / "tasks" / "panda_reach.py")
    result = run_scenario(scenario, "nullspace", steps=4)
    path = save_recording(result, tmp_path / "panda.npz")
    assert replay(path, dry_run=True, sticks=True) == 5
    assert main(["view", str(path), "--dry-run", "--sticks"]) == 0


@pytest.mark.parametrize(
    ("n", "dt"), [(1, 0.01), (2, 0.01), (101, 0.01), (2001, 0.005), (30001, 0.01)]
)
def test_animation_samples_keep_the_ends_and_bound_the_rate(n, dt):
    from taskqp.viewer import MAX_FPS, MAX_FRAMES, sample_frames

    idx = sample_frames(n, dt)
    assert idx[0] == 0 and idx[-1] == n - 1 and np.all(np.diff(idx) > 0)
    assert idx.size <= MAX_FRAMES + 1
    if idx.size > 2:
        stride = idx[1] - idx[0]
        assert np.all(np.diff(idx)[:-1] == stride)  # evenly spaced but for the last
        assert 1.0 / (stride * dt) <= MAX_FPS + 1e-9


def test_replayed_targets_are_the_ones_the_run_aimed_at():
    """The viewer recomputes targets with update(t, cfg); compare with those of the run itself."""
    from taskqp.viewer import sample_frames, target_tracks

    scenario = load_scenario("joint_limits")
    tip = scenario.stack[0].tasks[0]
    update = scenario.update
    seen: dict[int, np.ndarray] = {}

    def spy(t: float, cfg) -> None:
        update(t, cfg)
        seen[round(t / scenario.dt)] = tip.target.homogeneous.copy()

    scenario.update = spy
    result = run_scenario(scenario, "lexicographic", steps=60)
    idx = sample_frames(result.q.shape[0], result.dt)
    tracks = target_tracks(load_scenario(result.source), result, idx)
    assert list(tracks.frames) == ["tip"] and tracks.com is None and not tracks.boxes
    for i, k in enumerate(idx):
        np.testing.assert_allclose(tracks.frames["tip"][i], seen[int(k)], atol=1e-12)
    # the target really moves over the run
    assert np.linalg.norm(tracks.frames["tip"][-1][:3, 3] - tracks.frames["tip"][0][:3, 3]) > 0.05


def test_talos_targets_hold_the_com_box_and_the_com():
    from taskqp.viewer import target_tracks

    scenario = load_scenario(Path(__file__).resolve().parents[1] / "tasks" / "talos_whole_body.py")
    result = run_scenario(scenario, "lexicographic", steps=4)
    idx = np.arange(result.q.shape[0])
    tracks = target_tracks(load_scenario(result.source), result, idx)
    assert len(tracks.boxes) == 1 and len(tracks.frames) >= 4  # soles, hands, torso
    (box,) = tracks.boxes.values()
    assert np.all(box[:, 0] < box[:, 1])  # lower corner below the upper one
    model = scenario.robot.model
    data = model.createData()
    for i, q in enumerate(result.q):
        np.testing.assert_allclose(tracks.com[i], pin.centerOfMass(model, data, q), atol=1e-12)


def test_replayed_obstacles_are_where_the_run_put_them():
    """The obstacles of a collision task are drawn at the poses update() gave them."""
    from taskqp.viewer import sample_frames, target_tracks

    scenario = load_scenario(Path(__file__).resolve().parents[1] / "tasks" / "panda_obstacle.py")
    (avoid,) = scenario.constraints
    update = scenario.update
    seen: dict[int, list[np.ndarray]] = {}

    def spy(t: float, cfg) -> None:
        update(t, cfg)
        seen[round(t / scenario.dt)] = [o.pose.homogeneous.copy() for o in avoid.obstacles]

    scenario.update = spy
    result = run_scenario(scenario, "lexicographic", steps=30)
    idx = sample_frames(result.q.shape[0], result.dt)
    tracks = target_tracks(load_scenario(result.source), result, idx)
    assert list(tracks.obstacles) == [o.name for o in avoid.obstacles]
    for j, name in enumerate(tracks.obstacles):
        _, poses = tracks.obstacles[name]
        for i, k in enumerate(idx):
            np.testing.assert_allclose(poses[i], seen[int(k)][j], atol=1e-12)


def _drawn_extent(shape, local: np.ndarray) -> np.ndarray:
    """Corners (8, 3) of a meshcat shape's own box, placed by ``local``."""
    kind = type(shape).__name__
    if kind == "Sphere":
        half = np.full(3, shape.radius)
    elif kind == "Box":
        half = 0.5 * np.asarray(shape.lengths, float)
    elif kind == "Cylinder":  # along meshcat's y axis
        half = np.array([shape.radiusTop, shape.height / 2, shape.radiusTop])
    else:  # a triangle mesh: its vertices, as three.js receives them
        packed = shape.lower(None)["data"]["attributes"]["position"]["array"]
        points = np.frombuffer(packed.data, dtype=np.float32).astype(float).reshape(-1, 3)
        return points @ local[:3, :3].T + local[:3, 3]
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    return (signs * half) @ local[:3, :3].T + local[:3, 3]


@pytest.mark.parametrize(
    "obstacle",
    [
        tq.Sphere([0.1, 0.2, 0.3], 0.05),
        tq.Box(np.eye(4), [0.1, 0.2, 0.3]),
        tq.Cylinder(np.eye(4), radius=0.04, length=0.3),
        tq.Capsule(np.eye(4), radius=0.04, length=0.3),
        tq.ConvexMesh(np.random.default_rng(3).uniform(-0.1, 0.2, (12, 3))),
    ],
    ids=lambda o: o.name,
)
def test_drawn_obstacles_fill_the_shape_coal_measures(obstacle):
    """The union of the drawn parts spans coal's own bounding box of the shape."""
    pytest.importorskip("meshcat")
    import meshcat.geometry as g

    from taskqp.viewer import obstacle_parts

    corners = np.vstack([_drawn_extent(s, local) for s, local in obstacle_parts(g, obstacle)])
    aabb = obstacle.geometry.aabb_local
    # (a mesh reaches three.js in float32: 1e-7 m)
    np.testing.assert_allclose(corners.min(axis=0), aabb.min_, atol=1e-7)
    np.testing.assert_allclose(corners.max(axis=0), aabb.max_, atol=1e-7)


def test_a_drawn_half_space_lies_on_its_plane():
    pytest.importorskip("meshcat")
    import meshcat.geometry as g

    from taskqp.viewer import obstacle_parts

    floor = tq.HalfSpace(normal=[0.0, 1.0, 1.0], offset=0.3)
    ((shape, local),) = obstacle_parts(g, floor)
    corners = _drawn_extent(shape, local)
    heights = corners @ floor.normal
    # the square's top face is on n·x = offset, its thickness below it (the solid side)
    np.testing.assert_allclose(heights.max(), floor.offset, atol=1e-12)
    assert floor.offset - heights.min() <= 2e-3
    assert np.ptp(corners @ np.cross(floor.normal, [1.0, 0.0, 0.0])) > 1.0  # wide
