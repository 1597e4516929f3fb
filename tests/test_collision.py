"""Collision avoidance: geometry loading, distances against closed forms and meshes,
the damper's rate against finite differences, and the constraint held over runs."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest
from _backends import KERNEL
from hypothesis import given
from hypothesis import strategies as st

import taskqp as tq
from taskqp.collision.geometry import convex_collision_model
from taskqp.exceptions import (
    InvalidInputError,
    ShapeError,
    TaskDefinitionError,
    UnsupportedError,
    WrongTypeError,
)
from taskqp.robot import example_robot_data_dir
from taskqp.scenario import load_scenario, run_scenario

DT = 0.01
TIP_RADIUS = 0.05
LINK = 0.4
ROD_RADIUS = 0.03
HAND = "panda_hand_tcp"


# ---------------------------------------------------------------- fixtures
def planar_with_geometry(n_links: int = 4) -> tq.Robot:
    """A planar chain with a ball at its tip and a capsule along each link (built in code)."""
    robot = tq.Robot.planar(n_links=n_links, link_length=LINK)
    model = robot.model
    geom = pin.GeometryModel()
    along_x = pin.SE3(pin.utils.rotate("y", np.pi / 2), np.array([LINK / 2, 0.0, 0.0]))
    for i in range(1, n_links + 1):
        fid = model.getFrameId(f"link{i}")
        geom.addGeometryObject(
            pin.GeometryObject(f"rod{i}", i, fid, along_x, coal.Capsule(ROD_RADIUS, LINK))
        )
    tip = pin.SE3(np.eye(3), np.array([LINK, 0.0, 0.0]))
    geom.addGeometryObject(
        pin.GeometryObject(
            "tip", n_links, model.getFrameId("end_effector"), tip, coal.Sphere(TIP_RADIUS)
        )
    )
    # Self pairs: rods two or more links apart (adjacent rods touch at their joint).
    for i in range(n_links):
        for j in range(i + 2, n_links):
            geom.addCollisionPair(pin.CollisionPair(i, j))
    robot.set_collision_model(geom)
    return robot


@pytest.fixture(scope="module")
def chain() -> tq.Robot:
    return planar_with_geometry()


def tip_position(cfg: tq.Configuration) -> np.ndarray:
    return cfg.get_transform_frame_to_world("end_effector").translation


def by_name(task: tq.CollisionAvoidanceTask, cfg: tq.Configuration) -> dict[tuple[str, str], float]:
    return {(p.first, p.second): p.distance for p in task.pair_distances(cfg)}


def segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    t = np.clip((p - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
    return float(np.linalg.norm(p - (a + t * (b - a))))


# ------------------------------------------------------------ geometry
def test_collision_model_is_loaded_on_first_use_with_the_srdf_pairs_removed() -> None:
    robot = tq.Robot.from_example("panda")
    assert robot._collision_model is None  # nothing read before it is asked for
    geom = robot.collision_model
    names = [g.name for g in geom.geometryObjects]
    # The SRDF's disabled link pairs, read here with a plain XML parser.
    srdf = example_robot_data_dir() / "panda_description/srdf/panda.srdf"
    disabled = {
        frozenset((e.get("link1"), e.get("link2")))
        for e in ET.parse(srdf).getroot().iter("disable_collisions")
    }
    model = robot.model
    links = [model.frames[g.parentFrame].name for g in geom.geometryObjects]
    pairs = [(p.first, p.second) for p in geom.collisionPairs]
    assert pairs
    for a, b in pairs:
        assert frozenset((links[a], links[b])) not in disabled, (names[a], names[b])
        assert geom.geometryObjects[a].parentJoint != geom.geometryObjects[b].parentJoint
    # Every other pair on distinct joints is kept.
    n = len(names)
    expected = {
        (a, b)
        for a in range(n)
        for b in range(a + 1, n)
        if frozenset((links[a], links[b])) not in disabled
        and geom.geometryObjects[a].parentJoint != geom.geometryObjects[b].parentJoint
    }
    assert set(pairs) == expected


def test_robot_built_in_code_without_geometry_says_how_to_add_it() -> None:
    robot = tq.Robot.planar(3)
    assert not robot.has_collision_geometry
    task = tq.CollisionAvoidanceTask()
    with pytest.raises(UnsupportedError, match="set_collision_model"):
        task.min_distance(tq.Configuration(robot))


def test_collision_geometry_follows_locked_joints_and_bad_models_are_refused() -> None:
    full = tq.Robot.from_example("panda_with_fingers")
    locked = full.lock_joints(["panda_finger_joint1", "panda_finger_joint2"])
    geom = locked.collision_model  # read from the URDF onto the reduced model
    assert geom.ngeoms == full.collision_model.ngeoms
    assert max(g.parentJoint for g in geom.geometryObjects) < locked.model.njoints
    # The same shapes in the same world places as the full model at the locked posture.
    placed = []
    for robot, q in ((full, full.q0), (locked, locked.q0)):
        model, g = robot.model, robot.collision_model
        gd = pin.GeometryData(g)
        pin.updateGeometryPlacements(model, model.createData(), g, gd, q)
        placed.append({o.name: gd.oMg[i].homogeneous for i, o in enumerate(g.geometryObjects)})
    assert placed[0].keys() == placed[1].keys()
    for name, pose in placed[0].items():
        np.testing.assert_allclose(placed[1][name], pose, atol=1e-12)
    planar = tq.Robot.planar(2)
    with pytest.raises(WrongTypeError, match="GeometryModel"):
        planar.set_collision_model("meshes")
    with pytest.raises(ShapeError, match="joint"):
        planar.set_collision_model(planar_with_geometry(4).collision_model)


def test_hulls_are_conservative_and_close_to_the_meshes(panda: tq.Robot) -> None:
    """Hull distance ≤ mesh distance (a hull holds its mesh), within the error measured by
    benchmarks/collision_distance.py (max 96 mm on the Panda, at a concave shoulder)."""
    meshes = panda.collision_model
    hulls = convex_collision_model(meshes)
    data = panda.model.createData()
    md, hd = pin.GeometryData(meshes), pin.GeometryData(hulls)
    rng = np.random.default_rng(11)
    equal = 0
    for _ in range(15):
        q = pin.integrate(panda.model, panda.q0, 0.6 * rng.standard_normal(panda.nv))
        pin.updateGeometryPlacements(panda.model, data, meshes, md, q)
        pin.updateGeometryPlacements(panda.model, data, hulls, hd, q)
        pin.computeDistances(meshes, md)
        pin.computeDistances(hulls, hd)
        for rm, rh in zip(md.distanceResults, hd.distanceResults, strict=True):
            if rm.min_distance <= 0:
                continue
            assert rh.min_distance <= rm.min_distance + 1e-6
            assert rm.min_distance - rh.min_distance <= 0.1
            equal += abs(rm.min_distance - rh.min_distance) < 1e-4
    assert equal > 0.8 * 15 * len(meshes.collisionPairs)  # most pairs: the hull is exact


# -------------------------------------------------------- closed forms
def _tip_task(obstacle: tq.Obstacle) -> tq.CollisionAvoidanceTask:
    return tq.CollisionAvoidanceTask(
        obstacles=[obstacle], self_collision=False, geometries=["tip"], influence_distance=0.2
    )


@given(q=st.lists(st.floats(-2.0, 2.0), min_size=4, max_size=4))
def test_distances_to_each_obstacle_match_closed_forms(q: list[float]) -> None:
    robot = planar_with_geometry()
    cfg = tq.Configuration(robot, np.array(q))
    p = tip_position(cfg)
    rot = pin.utils.rotate("x", 0.3) @ pin.utils.rotate("z", 0.5)
    pose = pin.SE3(rot, np.array([0.3, -0.5, 0.2]))
    cube = np.array([[x, y, z] for x in (-0.1, 0.1) for y in (-0.15, 0.15) for z in (-0.2, 0.2)])

    def box_distance(size: np.ndarray) -> float:
        local = pose.actInv(p)
        outside = np.maximum(np.abs(local) - size / 2, 0.0)
        if outside.any():
            return float(np.linalg.norm(outside))
        return -float(np.min(size / 2 - np.abs(local)))

    axis = rot[:, 2]
    cases = [
        (tq.Sphere([0.5, 0.5, 0.1], 0.2), np.linalg.norm(p - [0.5, 0.5, 0.1]) - 0.2),
        (tq.HalfSpace([0, 1.0, 1.0], 0.1), p @ np.array([0, 1, 1]) / np.sqrt(2) - 0.1),
        (tq.Box(pose, [0.2, 0.3, 0.4]), box_distance(np.array([0.2, 0.3, 0.4]))),
        (tq.ConvexMesh(cube, pose), box_distance(np.array([0.2, 0.3, 0.4]))),
        (
            tq.Capsule(pose, 0.1, 0.6),
            segment_distance(p, pose.translation - 0.3 * axis, pose.translation + 0.3 * axis) - 0.1,
        ),
    ]
    local = pose.actInv(p)
    radial = np.hypot(local[0], local[1])
    if abs(local[2]) <= 0.3 and radial > 0.1:  # beside the cylinder's side
        cases.append((tq.Cylinder(pose, 0.1, 0.6), radial - 0.1))
    for obstacle, expected in cases:
        got = _tip_task(obstacle).min_distance(cfg)
        assert got == pytest.approx(expected - TIP_RADIUS, abs=1e-6), obstacle


def test_half_space_plane_in_world_follows_its_pose(rng) -> None:
    """Points of the posed plane (moved there by the pose) satisfy n · x = offset, and
    the solid side is n · x < offset."""
    for _ in range(5):
        normal = rng.standard_normal(3)
        pose = pin.SE3(pin.exp3(rng.standard_normal(3)), rng.standard_normal(3))
        plane = tq.HalfSpace(normal, offset=0.3, pose=pose)
        n_world, offset_world = plane.plane_in_world()
        n_local = normal / np.linalg.norm(normal)
        on_plane = pose.act(0.3 * n_local + np.cross(n_local, rng.standard_normal(3)))
        inside = pose.act(0.3 * n_local - 0.2 * n_local)
        assert n_world @ on_plane == pytest.approx(offset_world, abs=1e-12)
        assert n_world @ inside - offset_world == pytest.approx(-0.2, abs=1e-12)


def test_moving_an_obstacle_changes_the_distance(chain: tq.Robot) -> None:
    cfg = tq.Configuration(chain)
    ball = tq.Sphere(tip_position(cfg) + np.array([0.0, 0.3, 0.0]), 0.1)
    task = _tip_task(ball)
    assert task.min_distance(cfg) == pytest.approx(0.3 - 0.1 - TIP_RADIUS)
    ball.set_center(tip_position(cfg) + np.array([0.0, 0.25, 0.0]))
    assert task.min_distance(cfg) == pytest.approx(0.25 - 0.1 - TIP_RADIUS)
    assert len(task.active_pairs(cfg)) == 1  # inside dᵢ now, seen without moving the robot
    ball.pose = pin.SE3(np.eye(3), tip_position(cfg) + np.array([0.0, 0.5, 0.0]))
    assert task.active_pairs(cfg) == []


def test_pairs_chosen_by_geometry_link_and_ignore(chain) -> None:
    cfg = tq.Configuration(chain)
    wall = tq.HalfSpace([0.0, -1.0, 0.0], -0.5, name="wall")
    by_link = tq.CollisionAvoidanceTask(
        obstacles=[wall], self_collision=False, geometries=["link4"]
    )
    by_link.min_distance(cfg)
    assert by_link.pair_names == [("rod4", "wall")]
    every = tq.CollisionAvoidanceTask(obstacles=[wall], ignore=[("tip", "wall"), ("rod1", "rod3")])
    every.min_distance(cfg)
    names = set(every.pair_names)
    assert ("tip", "wall") not in names and ("rod1", "rod3") not in names
    assert {("rod2", "rod4"), ("rod1", "rod4"), ("rod1", "wall")} <= names
    assert len(names) == 2 + 4  # self pairs (1,4), (2,4); rods 1-4 against the wall


def test_min_distance_is_the_smallest_pair_distance(panda: tq.Robot, rng) -> None:
    """The pruned search against every pair computed exactly."""
    cfg = tq.Configuration(panda)
    hand = cfg.get_transform_frame_to_world(HAND).translation
    task = tq.CollisionAvoidanceTask(
        obstacles=[tq.Sphere(hand + np.array([0.1, 0.0, 0.0]), 0.05), tq.HalfSpace(offset=-0.01)]
    )
    for _ in range(10):
        cfg.update(pin.integrate(panda.model, panda.q0, 0.5 * rng.standard_normal(panda.nv)))
        # (GJK's warm start from the previous query moves the last digits only)
        exact = min(p.distance for p in task.pair_distances(cfg))
        assert task.min_distance(cfg) == pytest.approx(exact, abs=1e-9)


def test_broad_phase_bounds_never_exceed_the_exact_distance(panda, rng) -> None:
    """The bounding-ball and temporal bounds stay below every pair's exact distance along a
    random walk, with an obstacle that jumps now and then."""
    cfg = tq.Configuration(panda)
    ball = tq.Sphere(cfg.get_transform_frame_to_world(HAND).translation, 0.05)
    task = tq.CollisionAvoidanceTask(obstacles=[ball, tq.HalfSpace(offset=0.05)])
    q = panda.q0.copy()
    for k in range(60):
        q = pin.integrate(panda.model, q, 0.08 * rng.standard_normal(panda.nv))
        cfg.update(q)
        if k % 7 == 3:
            ball.set_center(ball.center + rng.uniform(-0.1, 0.1, 3))
        task.compute_bounds(cfg, DT)  # queries some pairs, and remembers their distances
        scene = task._scene
        bounds = scene.lower_bounds()
        exact = np.array([scene.distance(i) for i in range(scene.n_pairs)])
        assert np.all(bounds <= exact + 1e-9)
    assert task.queries < scene.n_pairs  # the broad phase did rule pairs out


# ------------------------------------------------------- the damper rate
def _check_rate(task: tq.CollisionAvoidanceTask, cfg: tq.Configuration, rng) -> int:
    """Each row's ``A v`` against the central difference of its pair's distance along v."""
    rows = task.compute_bounds(cfg, DT)
    pairs = task.active_pairs(cfg)
    m = len(pairs)
    assert rows.A.shape[0] >= m > 0
    # Rows past the active pairs pad the block (its size only grows): free rows.
    assert not rows.A[m:].any() and np.isneginf(rows.lower[m:]).all()
    assert np.isposinf(rows.upper).all()
    robot, q = cfg.robot, cfg.q
    h = 1e-6
    for _ in range(3):
        v = rng.standard_normal(cfg.nv)
        ahead = by_name(task, tq.Configuration(robot, pin.integrate(robot.model, q, h * v)))
        back = by_name(task, tq.Configuration(robot, pin.integrate(robot.model, q, -h * v)))
        for row, pair in zip(rows.A[:m], pairs, strict=True):
            key = (pair.first, pair.second)
            rate = (ahead[key] - back[key]) / (2 * h)
            assert row @ v == pytest.approx(rate, rel=1e-4, abs=1e-6), key
    cfg.update(q)
    return len(pairs)


@pytest.mark.parametrize(
    "obstacle",
    [
        tq.Sphere([1.0, 0.9, 0.05], 0.2, name="sphere"),
        tq.Box(pin.SE3(pin.utils.rotate("z", 0.4), np.array([1.0, 0.9, 0.0])), [0.3, 0.3, 0.3]),
        tq.Capsule(pin.SE3(pin.utils.rotate("x", 1.2), np.array([1.0, 0.9, 0.0])), 0.1, 0.4),
        tq.Cylinder(pin.SE3(pin.utils.rotate("x", 0.3), np.array([1.0, 0.9, 0.0])), 0.15, 0.4),
        tq.HalfSpace([-0.3, -1.0, 0.0], -0.75),
        tq.ConvexMesh(
            np.random.default_rng(1).uniform(-0.15, 0.15, (20, 3)),
            pin.SE3(np.eye(3), np.array([1.0, 0.9, 0.0])),
        ),
    ],
    ids=lambda o: type(o).__name__,
)
def test_damper_rate_matches_finite_differences_for_every_shape(obstacle, chain, rng) -> None:
    q = np.array([0.9, 0.3, -0.2, 0.1])
    cfg = tq.Configuration(chain, q)
    task = tq.CollisionAvoidanceTask(
        obstacles=[obstacle], self_collision=False, influence_distance=1.0, gain=0.1
    )
    assert _check_rate(task, cfg, rng) >= 1


def test_damper_rate_of_self_pairs_matches_finite_differences(chain, panda, rng) -> None:
    # The chain folded back on itself: rods 1 and 3 close.
    cfg = tq.Configuration(chain, np.array([0.0, 2.0, 2.0, 0.0]))
    task = tq.CollisionAvoidanceTask(influence_distance=0.5, gain=0.1)
    assert _check_rate(task, cfg, rng) >= 1
    # The Panda's hulls (polytopes: nearest features are vertices, edges and faces).
    cfg = tq.Configuration(panda, np.array([0.0, 0.2, 0.0, -2.6, 0.0, 2.9, 0.8]))
    task = tq.CollisionAvoidanceTask(influence_distance=0.15, gain=0.5)
    assert _check_rate(task, cfg, rng) >= 1


def test_rows_after_a_report_at_another_configuration_are_this_configurations(panda) -> None:
    """A distance report rewrites coal's results; rows asked again at the first
    configuration must not be built from the report's witnesses."""
    near = tq.Configuration(panda, np.array([0.0, 0.2, 0.0, -2.6, 0.0, 2.9, 0.8]))
    far = tq.Configuration(panda)
    task = tq.CollisionAvoidanceTask(influence_distance=0.15, gain=0.5)
    first = task.compute_bounds(near, DT)
    assert np.isfinite(first.lower).any()
    task.pair_distances(far)
    task.min_distance(far)
    again = task.compute_bounds(near, DT)
    # Recomputed from scratch by a fresh task at the same configuration.
    fresh = tq.CollisionAvoidanceTask(influence_distance=0.15, gain=0.5).compute_bounds(near, DT)
    m = int(np.isfinite(fresh.lower).sum())
    np.testing.assert_allclose(again.A[:m], fresh.A[:m], atol=1e-9)
    np.testing.assert_allclose(again.lower[:m], fresh.lower[:m], atol=1e-9)


def test_rows_grow_to_the_most_pairs_seen_and_padding_rows_are_free(chain) -> None:
    cfg = tq.Configuration(chain)
    ball = tq.Sphere(tip_position(cfg) + np.array([0.0, 0.12, 0.0]), 0.05)
    task = _tip_task(ball)
    assert task.compute_bounds(cfg, DT).A.shape[0] == 1
    ball.set_center(tip_position(cfg) + np.array([0.0, 1.0, 0.0]))  # out of reach
    rows = task.compute_bounds(cfg, DT)
    assert rows.A.shape == (1, cfg.nv) and not rows.A.any() and np.isneginf(rows.lower[0])


def test_damper_rate_on_a_floating_base_matches_finite_differences(talos, rng) -> None:
    """Talos: the free-flyer's columns (a twist in the base's own axes) and the legs' and
    arms' hulls, against a floor obstacle and the robot's own pairs."""
    cfg = tq.Configuration(talos)
    floor = tq.HalfSpace(offset=-0.005)  # just under the soles
    task = tq.CollisionAvoidanceTask(obstacles=[floor], influence_distance=0.05, gain=0.1)
    assert _check_rate(task, cfg, rng) >= 5


def test_penetrating_pair_has_negative_distance_and_a_row_that_pushes_apart(chain) -> None:
    cfg = tq.Configuration(chain)
    ball = tq.Sphere(tip_position(cfg) + np.array([0.0, 0.06, 0.0]), 0.05)  # 4 cm overlap
    task = _tip_task(ball)
    task.set_distances(0.01, 0.1)
    (pair,) = task.active_pairs(cfg)
    assert pair.distance == pytest.approx(0.06 - 0.05 - TIP_RADIUS, abs=1e-6)
    rows = task.compute_bounds(cfg, DT)
    assert rows.lower[0] > 0  # ḋ must be positive: the pair must move apart
    solver = tq.Solver(tq.Stack([[tq.PostureTask(cost=1.0)]]), constraints=[task])
    previous = pair.distance
    for _ in range(100):  # (d − dₛ) shrinks by about 1 − ξ dt / (dᵢ − dₛ) per step
        cfg.integrate_inplace(solver.solve(cfg, DT), DT)
        now = task.min_distance(cfg)
        if previous < task.safety_distance - 1e-6:
            assert now > previous  # pushed apart while inside dₛ
        assert now >= previous - 1e-9  # and never back in
        previous = now
    assert previous >= task.safety_distance - 1e-3


# --------------------------------------------------------- in the solver
BACKENDS = ["daqp", "proxsuite", "osqp", *KERNEL]


def _panda_toward_ball(panda: tq.Robot):
    cfg = tq.Configuration(panda)
    start = cfg.get_transform_frame_to_world(HAND)
    ball = tq.Sphere(start.translation + np.array([0.2, 0.0, 0.0]), 0.06, name="ball")
    target = pin.SE3(start.rotation, ball.center.copy())  # the hand is sent into the ball
    hand = tq.FrameTask(HAND, target, position_cost=1.0, orientation_cost=0.1, gain=0.3)
    collision = tq.CollisionAvoidanceTask(
        obstacles=[ball], safety_distance=0.02, influence_distance=0.08, gain=0.4
    )
    return cfg, hand, collision


@pytest.mark.parametrize("method", ["lexicographic", "weighted"])
@pytest.mark.parametrize("backend", BACKENDS)
def test_arm_driven_into_a_ball_never_comes_closer_than_the_safety_distance(
    panda, method, backend
) -> None:
    cfg, hand, collision = _panda_toward_ball(panda)
    stack = tq.Stack([[hand], [tq.PostureTask(cost=0.01, gain=0.1)]])
    limits = [tq.ConfigurationLimit(), tq.VelocityLimit()]
    solver = tq.Solver(stack, method=method, solver=backend, constraints=[collision], limits=limits)
    free = tq.Solver(stack, method=method, solver=backend, limits=limits)
    free_cfg = tq.Configuration(panda)
    closest = free_closest = np.inf
    for _ in range(150):
        v = solver.solve(cfg, DT)
        # The damper row holds at the solution, measured by the distance itself.
        for pair in collision.active_pairs(cfg):
            h = 1e-6
            ahead = by_name(collision, tq.Configuration(panda, cfg.integrate(v, h)))
            rate = (ahead[(pair.first, pair.second)] - pair.distance) / h
            bound = -collision.gain * (pair.distance - 0.02) / (0.08 - 0.02)
            assert rate >= bound - 1e-4
        cfg.integrate_inplace(v, DT)
        free_cfg.integrate_inplace(free.solve(free_cfg, DT), DT)
        closest = min(closest, collision.min_distance(cfg))
        free_closest = min(free_closest, collision.min_distance(free_cfg))
    assert closest >= 0.02 - 1e-3
    assert free_closest < 0.0  # without the constraint the hand enters the ball


def test_collision_level_below_the_hand_yields_where_the_constraint_does_not(panda) -> None:
    """Below the hand, collision is only minimised: the hand reaches a target in the ball
    (which the hard constraint forbids); a target outside the influence zone is reached by
    both."""
    outcomes = {}
    for where in ("constraint", "below"):
        cfg, hand, collision = _panda_toward_ball(panda)
        posture = tq.PostureTask(cost=0.01, gain=0.1)
        if where == "constraint":
            solver = tq.Solver(tq.Stack([[hand], [posture]]), constraints=[collision])
        else:
            solver = tq.Solver(tq.Stack([[hand], [collision], [posture]]))
        for _ in range(200):
            cfg.integrate_inplace(solver.solve(cfg, DT), DT)
        error = np.linalg.norm(
            cfg.get_transform_frame_to_world(HAND).translation - hand.target.translation
        )
        outcomes[where] = (error, collision.min_distance(cfg))
    assert outcomes["below"][0] < 1e-4  # tracked exactly, through the ball
    assert outcomes["below"][1] < 0.0
    assert outcomes["constraint"][0] > 0.05  # held off by the ball
    assert outcomes["constraint"][1] >= 0.02 - 1e-3
    # A target that needs no collision: both track it exactly.
    for where in ("constraint", "below"):
        cfg, hand, collision = _panda_toward_ball(panda)
        away = hand.target.copy()
        away.translation = cfg.get_transform_frame_to_world(HAND).translation + np.array(
            [0, 0.1, 0.05]
        )
        hand.set_target(away)
        posture = tq.PostureTask(cost=0.01, gain=0.1)
        levels = [[hand], [posture]] if where == "constraint" else [[hand], [collision], [posture]]
        solver = tq.Solver(
            tq.Stack(levels), constraints=[collision] if where == "constraint" else []
        )
        for _ in range(100):
            cfg.integrate_inplace(solver.solve(cfg, DT), DT)
        assert (
            np.linalg.norm(cfg.get_transform_frame_to_world(HAND).translation - away.translation)
            < 1e-4
        )


# proxsuite reports PROXQP_DUAL_INFEASIBLE on the cascade's level-3 QP once 10 collision
# rows of rank 3 are carried down (the same with a LinearInequalityTask holding those
# rows); the cascade then re-solves that QP on an exact backend (last_result.fallback).
@pytest.mark.parametrize("backend", BACKENDS)
def test_collision_as_the_top_level_holds_like_a_constraint(panda, backend) -> None:
    """As an inequality level above the hand (no hard constraint), the lexicographic
    hierarchy keeps dₛ on every backend; the weighted QP, where the level is one more
    cost (slacks weighted by 100²), keeps it within a millimetre too."""
    for method in ("lexicographic", "weighted"):
        cfg, hand, collision = _panda_toward_ball(panda)
        collision.set_cost(100.0)
        stack = tq.Stack([[collision], [hand], [tq.PostureTask(cost=0.01, gain=0.1)]])
        solver = tq.Solver(stack, method=method, solver=backend)
        closest = np.inf
        for _ in range(120):
            cfg.integrate_inplace(solver.solve(cfg, DT), DT)
            closest = min(closest, collision.min_distance(cfg))
        assert closest >= 0.02 - 1e-3, method


def test_closed_form_refuses_the_collision_task(panda) -> None:
    cfg, hand, collision = _panda_toward_ball(panda)
    solver = tq.Solver(tq.Stack([[collision], [hand]]), method="nullspace")
    with pytest.raises(UnsupportedError, match="inequality"):
        solver.solve(cfg, DT)


# ------------------------------------------------------------ bad input
def test_bad_arguments_are_named() -> None:
    with pytest.raises(TaskDefinitionError, match="influence_distance"):
        tq.CollisionAvoidanceTask(safety_distance=0.05, influence_distance=0.05)
    with pytest.raises(TaskDefinitionError, match="gain"):
        tq.CollisionAvoidanceTask(gain=0.0)
    with pytest.raises(WrongTypeError, match="obstacles"):
        tq.CollisionAvoidanceTask(obstacles=[coal.Sphere(0.1)])
    with pytest.raises(TaskDefinitionError, match="nothing to check"):
        tq.CollisionAvoidanceTask(self_collision=False)
    with pytest.raises(TaskDefinitionError, match="repeat"):
        tq.CollisionAvoidanceTask(obstacles=[tq.Sphere([0, 0, 0], 1.0)] * 2)
    with pytest.raises(InvalidInputError, match="radius"):
        tq.Sphere([0, 0, 0], -1.0)
    with pytest.raises(InvalidInputError, match="size"):
        tq.Box(pin.SE3.Identity(), [0.1, 0.0, 0.1])
    with pytest.raises(ShapeError, match="volume"):
        tq.ConvexMesh(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0.0]]))
    with pytest.raises(InvalidInputError, match="pose"):
        tq.Box("here", [0.1, 0.1, 0.1])


def test_gain_too_large_for_the_step_and_unknown_geometry_are_refused(chain) -> None:
    cfg = tq.Configuration(chain)
    fast = tq.CollisionAvoidanceTask(safety_distance=0.0, influence_distance=0.05, gain=10.0)
    with pytest.raises(TaskDefinitionError, match="lower the gain"):
        fast.compute_bounds(cfg, DT)
    unknown = tq.CollisionAvoidanceTask(obstacles=[tq.HalfSpace()], geometries=["hand"])
    with pytest.raises(InvalidInputError, match="hand"):
        unknown.min_distance(cfg)
    with pytest.raises(UnsupportedError, match="joint vector"):
        fast.min_distance(tq.JointSpaceConfiguration(np.zeros(3)))


# -------------------------------------------------------------- scenario
@pytest.mark.parametrize("method", ["lexicographic", "weighted"])
def test_panda_obstacle_scenario_keeps_the_safety_distance_and_passes_through_without(method):
    """Over the whole run, from the recorded configurations (a fresh task measures them):
    the constraint keeps dₛ − 1 mm; the same run without it goes through the obstacles."""
    path = Path(__file__).resolve().parents[1] / "tasks" / "panda_obstacle.py"
    closest = {}
    for on in (True, False):
        scenario = load_scenario(path, collision=on)
        result = run_scenario(scenario, method)
        assert result.failures == []
        source = load_scenario(path).constraints[0]
        fresh = tq.CollisionAvoidanceTask(
            obstacles=source.obstacles, safety_distance=source.safety_distance
        )
        cfg = tq.Configuration(scenario.robot)
        distances = []
        for q in result.q[::5]:
            cfg.update(q)
            distances.append(fresh.min_distance(cfg))
        closest[on] = min(distances)
    assert closest[True] >= 0.02 - 1e-3
    assert closest[False] < 0.0


# ------------------------------------------------------ moving obstacles
def _moved(obstacle: tq.Obstacle, pose: pin.SE3, h: float) -> pin.SE3:
    """``pose`` carried ``h`` seconds along the obstacle's twist (origin velocity, world ω)."""
    linear, angular = obstacle.velocity
    return pin.SE3(pin.exp3(h * angular) @ pose.rotation, pose.translation + h * linear)


@pytest.mark.parametrize("kind", ["sphere", "box"])
def test_a_moving_obstacles_speed_enters_the_rate_as_finite_differences_show(
    kind, chain, rng
) -> None:
    """With the obstacle moving too, the distance changes at A v + nᵀ ṗ₂: the rows' lower
    sides fall by nᵀ ṗ₂ (the approach speed), checked against central differences of the
    distance with both the chain and the obstacle moved."""
    q = np.array([0.9, 0.3, -0.2, 0.1])
    cfg = tq.Configuration(chain, q)
    pose = pin.SE3(pin.utils.rotate("z", 0.4), tip_position(cfg) + np.array([0.05, 0.25, 0.0]))
    obstacle = (
        tq.Sphere(pose.translation, 0.1)
        if kind == "sphere"
        else tq.Box(pose, [0.15, 0.1, 0.2], name="box")
    )
    task = _tip_task(obstacle)
    still = task.compute_bounds(cfg, DT)
    obstacle.set_velocity(rng.uniform(-0.3, 0.3, 3), rng.uniform(-1.0, 1.0, 3))
    moving = task.compute_bounds(cfg, DT)
    np.testing.assert_array_equal(moving.A, still.A)
    (pair,) = task.active_pairs(cfg)
    approach = pair.normal @ obstacle.point_velocity(pair.point_second)[0]
    assert abs(approach) > 1e-3
    assert moving.lower[0] == pytest.approx(still.lower[0] - approach, abs=1e-12)
    h = 1e-6
    v = rng.standard_normal(cfg.nv)
    distances = []
    for sign in (1.0, -1.0):
        obstacle.set_pose(_moved(obstacle, pose, sign * h))
        distances.append(task.min_distance(tq.Configuration(chain, q + sign * h * v)))
    obstacle.set_pose(pose)
    rate = (distances[0] - distances[1]) / (2 * h)
    assert moving.A[0] @ v + (still.lower[0] - moving.lower[0]) == pytest.approx(rate, rel=1e-4)


def test_the_arm_gives_way_to_an_approaching_ball_only_when_told_its_speed(chain) -> None:
    """A ball driven at the resting chain's tip at 0.3 m/s: with its velocity fed forward the
    tip keeps the safety distance; told nothing, the damper sees the gap only once it has
    shrunk and the ball comes closer."""
    ds, di = 0.02, 0.2
    closest = {}
    for told in (True, False):
        cfg = tq.Configuration(chain, np.array([0.3, 0.4, 0.3, 0.2]))
        start = tip_position(cfg) + np.array([0.0, 0.4, 0.0])
        ball = tq.Sphere(start, 0.05)
        speed = np.array([0.0, -0.3, 0.0])
        if told:
            ball.set_velocity(speed)
        task = tq.CollisionAvoidanceTask(
            obstacles=[ball], self_collision=False, safety_distance=ds, influence_distance=di,
            gain=0.5,
        )  # fmt: skip
        posture = tq.PostureTask(cost=1.0, gain=0.5)
        posture.set_target(cfg.q)
        limits = [tq.VelocityLimit(v_max=3.0)]
        solver = tq.Solver(tq.Stack([[posture]]), limits=limits, constraints=[task])
        closest[told] = np.inf
        for k in range(120):
            ball.set_center(start + speed * DT * k)
            cfg.integrate_inplace(solver.solve(cfg, DT), DT)
            ball.set_center(start + speed * DT * (k + 1))
            closest[told] = min(closest[told], task.min_distance(cfg))
    assert closest[True] >= ds - 1e-3
    assert closest[False] < closest[True] - 5e-3
