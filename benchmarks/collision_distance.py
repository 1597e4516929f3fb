"""Convex hulls against the exact meshes: the distance error they introduce and what they save.

    python benchmarks/collision_distance.py [--configs 200] [--robots panda talos]

For each robot, at random configurations near the reference posture, every
self-collision pair's distance is computed twice by coal: between the URDF's
collision meshes (exact, what ``pin.computeDistances`` gives on the loaded
``GeometryModel``) and between their convex hulls (what
``CollisionAvoidanceTask`` uses). A hull contains its mesh, so the hull
distance is at most the mesh distance: the error ``mesh − hull`` is ≥ 0 (the
hull is conservative). Reported: the error over all pairs, and over the
pairs that matter (mesh distance below 0.1 m); the time of one call over all
pairs, meshes and hulls (best of 5 repeats). Pairs whose meshes overlap
(signed distance ≤ 0 for meshes is not defined by coal's BVH distance) are
left out of the error statistics.
"""

from __future__ import annotations

import argparse
import timeit

import numpy as np
import pinocchio as pin

import taskqp as tq
from taskqp.collision.geometry import convex_collision_model


def _configurations(robot: tq.Robot, count: int, rng: np.random.Generator) -> list[np.ndarray]:
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    out = []
    for _ in range(count):
        q = pin.integrate(robot.model, robot.q0, 0.6 * rng.standard_normal(robot.nv))
        finite = (lo > -1e10) & (hi < 1e10)
        q[finite] = np.clip(q[finite], lo[finite], hi[finite])
        out.append(q)
    return out


def measure(name: str, count: int, seed: int = 3) -> dict[str, float]:
    robot = tq.Robot.from_example(name)
    meshes = robot.collision_model
    hulls = convex_collision_model(meshes)
    data = robot.model.createData()
    mesh_data, hull_data = pin.GeometryData(meshes), pin.GeometryData(hulls)
    errors, near = [], []
    rng = np.random.default_rng(seed)
    for q in _configurations(robot, count, rng):
        pin.updateGeometryPlacements(robot.model, data, meshes, mesh_data, q)
        pin.updateGeometryPlacements(robot.model, data, hulls, hull_data, q)
        pin.computeDistances(meshes, mesh_data)
        pin.computeDistances(hulls, hull_data)
        d_mesh = np.array([r.min_distance for r in mesh_data.distanceResults])
        d_hull = np.array([r.min_distance for r in hull_data.distanceResults])
        ok = d_mesh > 0
        errors.append((d_mesh - d_hull)[ok])
        near.append((d_mesh - d_hull)[ok & (d_mesh < 0.1)])
    err, err_near = np.concatenate(errors), np.concatenate(near)

    def best(fn) -> float:
        return min(timeit.repeat(fn, number=20, repeat=5)) / 20 * 1e6

    t_mesh = best(lambda: pin.computeDistances(meshes, mesh_data))
    t_hull = best(lambda: pin.computeDistances(hulls, hull_data))
    return {
        "pairs": len(meshes.collisionPairs),
        "error_max_mm": 1e3 * float(err.max()),
        "error_p95_mm": 1e3 * float(np.percentile(err, 95)),
        "error_median_mm": 1e3 * float(np.median(err)),
        "near_pairs": int(err_near.size),
        "near_error_max_mm": 1e3 * float(err_near.max()) if err_near.size else float("nan"),
        "near_error_p95_mm": (
            1e3 * float(np.percentile(err_near, 95)) if err_near.size else float("nan")
        ),
        "hull_above_mesh_mm": 1e3 * float(max(0.0, -err.min())),
        "mesh_call_us": t_mesh,
        "hull_call_us": t_hull,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--configs", type=int, default=200)
    parser.add_argument("--robots", nargs="+", default=["panda", "talos"])
    args = parser.parse_args()
    for name in args.robots:
        r = measure(name, args.configs)
        print(
            f"{name}: {r['pairs']} pairs, {args.configs} configurations\n"
            f"  mesh − hull distance (m, ≥ 0 = hull conservative): max {r['error_max_mm']:.2f} mm, "
            f"95% {r['error_p95_mm']:.2f} mm, median {r['error_median_mm']:.3f} mm; "
            f"hull above mesh at most {r['hull_above_mesh_mm']:.4f} mm\n"
            f"  pairs nearer than 0.1 m ({r['near_pairs']}): max {r['near_error_max_mm']:.2f} mm, "
            f"95% {r['near_error_p95_mm']:.2f} mm\n"
            f"  one call over all pairs: meshes {r['mesh_call_us']:.0f} µs, "
            f"hulls {r['hull_call_us']:.0f} µs"
        )


if __name__ == "__main__":
    main()
