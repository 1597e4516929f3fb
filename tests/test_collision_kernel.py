"""The collision scene's compiled parts against their Python references.

The compiled scene (``taskqp._collision``, coal in C++) against the queries through
pinocchio, on every obstacle type.

The broad phase (``taskqp._kernel.BroadPhase`` against
:class:`taskqp.collision.broad_phase.BroadPhase`) along a random walk with moving
obstacles and a half-space, and the damper rows (``taskqp._kernel.damper_rows``
against :func:`taskqp.collision.damper_rows.damper_rows`) on random
pairs; then one task run each way gives the same rows.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import taskqp as tq
from taskqp import kernel
from taskqp.collision.broad_phase import make_broad_phase
from taskqp.collision.damper_rows import damper_rows
from taskqp.collision.scene import CollisionScene
from taskqp.kernel import collision as collision_kernel

pytestmark = pytest.mark.skipif(not kernel.available(), reason="the kernel is not built here")

DT = 0.01
HAND = "panda_hand_tcp"


def _with_broad_phase(scene: CollisionScene, compiled: bool) -> CollisionScene:
    """The scene with a fresh broad phase of the chosen kind (before its first update)."""
    radii = np.concatenate([scene.radii, [o.bounding_ball()[1] for o in scene.obstacles]])
    scene.broad = make_broad_phase(
        scene.first, scene.second, scene.slot_of, scene.centres_joint, radii, compiled=compiled
    )
    return scene


def _obstacles(cfg: tq.Configuration) -> list:
    hand = cfg.get_transform_frame_to_world(HAND).translation
    return [tq.Sphere(hand, 0.05, name="ball"), tq.HalfSpace(offset=0.05, name="floor")]


def test_compiled_broad_phase_gives_the_references_candidates_and_bounds(panda, rng) -> None:
    cfg = tq.Configuration(panda)
    obstacles = _obstacles(cfg)
    scenes = [
        _with_broad_phase(CollisionScene(panda, obstacles, True, None, [], compiled=False), kind)
        for kind in (True, False)
    ]
    assert type(scenes[0].broad) is not type(scenes[1].broad)
    q = panda.q0.copy()
    seen = 0
    for k in range(80):
        q = pin.integrate(panda.model, q, 0.05 * rng.standard_normal(panda.nv))
        cfg.update(q)
        if k % 9 == 4:  # the ball jumps: its pairs' known bounds are dropped
            obstacles[0].set_center(obstacles[0].center + rng.uniform(-0.1, 0.1, 3))
        out = []
        for scene in scenes:
            scene.update(cfg)
            candidates = scene.candidates(0.08)
            distances = scene.distances(candidates)
            out.append((candidates, distances, scene.lower_bounds(), scene.broad.centres))
        (c0, d0, b0, x0), (c1, d1, b1, x1) = out
        np.testing.assert_array_equal(c0, c1)
        np.testing.assert_allclose(d0, d1, rtol=0, atol=1e-15)
        np.testing.assert_allclose(b0, b1, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(x0, x1, rtol=0, atol=1e-12)
        seen += c0.size
    assert 0 < seen < 80 * scenes[0].n_pairs  # pairs were queried, and some ruled out


def test_compiled_broad_phase_refuses_inconsistent_input() -> None:
    cls = kernel.module().BroadPhase
    one = np.array([0], dtype=np.int64)
    with pytest.raises(ValueError, match="unknown shape"):
        cls(
            one,
            np.array([5], dtype=np.int64),
            np.zeros(2, dtype=np.int64),
            np.zeros((2, 3)),
            np.ones(2),
        )
    phase = cls(one, one + 1, np.zeros(2, dtype=np.int64), np.zeros((2, 3)), np.ones(2))
    with pytest.raises(IndexError):
        phase.remember(np.array([3], dtype=np.int64), np.array([0.1]))
    with pytest.raises(ValueError, match="joints, 4, 4"):
        phase.place(np.zeros((1, 3, 4)))


def test_compiled_damper_rows_equal_the_reference(rng) -> None:
    nv, n_pairs, m = 13, 30, 9
    normals = rng.standard_normal((m, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    points = rng.uniform(-1, 1, (m, 3))
    J = np.asfortranarray(rng.standard_normal((6, nv)))  # data.J is column-major
    support = rng.integers(-1, 2, (n_pairs, nv)).astype(float)
    pairs = rng.choice(n_pairs, m, replace=False).astype(np.int64)
    distances = rng.uniform(-0.01, 0.05, m)
    outputs = []
    for write in (damper_rows, kernel.module().damper_rows):
        A, lower = np.zeros((m + 4, nv)), np.full(m + 4, -np.inf)
        write(normals, points, J, support, pairs, distances, 0.01, 0.05, 0.3, A, lower)
        outputs.append((A, lower))
    (A0, l0), (A1, l1) = outputs
    np.testing.assert_allclose(A1, A0, rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(l1, l0, rtol=1e-14, atol=0)
    assert not A1[m:].any() and np.isneginf(l1[m:]).all()  # rows past m untouched
    # One row by hand: the rate of the pair's distance is nᵀ(J₂ − J₁)v = [n; p × n]ᵀ J on
    # the columns moving one side only, signed by the side.
    i = 4
    w = np.concatenate([normals[i], np.cross(points[i], normals[i])])
    np.testing.assert_allclose(A1[i], (w @ J) * support[pairs[i]], rtol=1e-13, atol=1e-14)
    with pytest.raises(ValueError, match="pair index"):
        bad = pairs.copy()
        bad[0] = n_pairs
        kernel.module().damper_rows(
            normals, points, J, support, bad, distances, 0.01, 0.05, 0.3, A1, l1
        )


def test_task_rows_are_the_same_with_either_broad_phase(panda, rng) -> None:
    cfg = tq.Configuration(panda, np.array([0.0, 0.2, 0.0, -2.6, 0.0, 2.9, 0.8]))
    rows = []
    for compiled in (True, False):
        task = tq.CollisionAvoidanceTask(obstacles=_obstacles(cfg), influence_distance=0.15)
        task._scene = _with_broad_phase(
            CollisionScene(panda, task.obstacles, True, None, [], compiled=False), compiled
        )
        rows.append(task.compute_bounds(cfg, DT))
    assert rows[0].A.shape[0] > 0
    np.testing.assert_allclose(rows[0].A, rows[1].A, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(rows[0].lower, rows[1].lower)


# ------------------------------------------------- the compiled scene (coal in C++)
def _every_obstacle(cfg: tq.Configuration) -> list:
    hand = cfg.get_transform_frame_to_world(HAND).translation
    turn = pin.utils.rotate("x", 0.5) @ pin.utils.rotate("z", 0.3)
    return [
        tq.Sphere(hand + np.array([0.1, 0.0, 0.0]), 0.05, name="sphere"),
        tq.Box(pin.SE3(turn, hand + np.array([0.0, 0.15, 0.0])), [0.1, 0.05, 0.08], name="box"),
        tq.Capsule(pin.SE3(turn, hand + np.array([0.0, -0.15, 0.05])), 0.03, 0.2, name="capsule"),
        tq.Cylinder(pin.SE3(turn, hand + np.array([-0.1, 0.0, 0.1])), 0.04, 0.15, name="cylinder"),
        tq.HalfSpace(offset=0.05, name="floor"),
        tq.ConvexMesh(
            np.random.default_rng(3).uniform(-0.06, 0.06, (16, 3)),
            pin.SE3(turn, hand + np.array([0.0, 0.0, 0.15])),
            name="mesh",
        ),
    ]


@pytest.mark.skipif(not collision_kernel.available(), reason=collision_kernel.REASON or "n/a")
def test_compiled_scene_gives_the_distances_and_rows_of_the_queries_through_pinocchio(
    panda, rng
) -> None:
    """Every obstacle type and the Panda's hulls, along a random walk with moving obstacles:
    the same pairs queried, the same distances (GJK's tolerance), and the same witnesses and
    rows wherever the nearest points are unique (parallel faces have many)."""
    cfg = tq.Configuration(panda)
    obstacles = _every_obstacle(cfg)
    compiled = CollisionScene(panda, obstacles, True, None, [], compiled=True)
    queried = CollisionScene(panda, obstacles, True, None, [], compiled=False)
    assert compiled.compiled is not None and queried.compiled is None
    q = panda.q0.copy()
    rows_compared = 0
    for k in range(60):
        q = pin.integrate(panda.model, q, 0.05 * rng.standard_normal(panda.nv))
        cfg.update(q)
        if k % 7 == 2:
            obstacles[k % len(obstacles)].pose = pin.SE3(
                pin.utils.rotate("y", rng.uniform(-1, 1)),
                cfg.get_transform_frame_to_world(HAND).translation + rng.uniform(-0.2, 0.2, 3),
            )
        out = []
        for scene in (compiled, queried):
            scene.update(cfg)
            pairs = scene.candidates(0.1)
            distances = scene.distances(pairs)
            A, lower = np.zeros((pairs.size, cfg.nv)), np.zeros(pairs.size)
            scene.damper_rows(pairs, distances, cfg.data.J, 0.01, 0.1, 0.5, A, lower)
            out.append((pairs, distances, A, lower, [scene.witness(int(p)) for p in pairs]))
        (p0, d0, A0, l0, w0), (p1, d1, A1, l1, w1) = out
        np.testing.assert_array_equal(p0, p1)
        np.testing.assert_allclose(d0, d1, rtol=0, atol=1e-8)
        np.testing.assert_allclose(l0, l1, rtol=0, atol=1e-6)
        for i, (a, b) in enumerate(zip(w0, w1, strict=True)):
            assert (a.first, a.second) == (b.first, b.second)
            # GJK stops within 1e-10 m of the distance: on a curved side (capsule, cylinder,
            # sphere) the nearest points are then known to ~√(1e-10 m · radius), a few µm.
            if np.abs(a.point_first - b.point_first).max() < 1e-5:
                assert np.abs(a.normal - b.normal).max() < 1e-4, (a, b)
                np.testing.assert_allclose(A0[i], A1[i], rtol=0, atol=1e-4)
                rows_compared += 1
        # the broad phases remembered the same distances
        np.testing.assert_allclose(compiled.lower_bounds(), queried.lower_bounds(), atol=1e-8)
    assert rows_compared > 100


def test_shapes_the_compiled_scene_does_not_build_are_queried_through_pinocchio(panda) -> None:
    ball = tq.Sphere([0.5, 0.0, 0.5], 0.05)
    ball.geometry.setSweptSphereRadius(0.01)  # not a shape the compiled scene builds
    assert collision_kernel.shape_spec(ball.geometry, keep_triangles=False) is None
    scene = CollisionScene(panda, [ball], True, None, [])
    assert scene.compiled is None
    cfg = tq.Configuration(panda)
    scene.update(cfg)
    pairs = scene.candidates(np.inf)
    assert pairs.size == scene.n_pairs and np.all(np.isfinite(scene.distances(pairs)))
