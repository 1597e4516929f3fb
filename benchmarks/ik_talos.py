"""Talos reaching with its left hand: both soles hard constraints, the CoM in a box.

Targets: positions of the left gripper drawn in a box in front of and around its start
(seeded). Stack: hard soles (constraints, tolerance 1e-6 m / 1e-6 rad), level 1 the CoM
inside the support box, level 2 the hand (position, 1e-4 m), level 3 a light posture.
Reports success, iterations, ms per solve, the worst sole drift and the worst CoM box
excess at the returned configurations, measured by an independent FK.

    python benchmarks/ik_talos.py --targets 200        # writes results/ik_talos.{md,json}
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pinocchio as pin
from ik_common import machine, write

import taskqp as tq
from taskqp import ik

SOLES = ("left_sole_link", "right_sole_link")
HAND = "gripper_left_base_link"
#: Hand targets: start + uniform offsets in this box (m, world axes).
OFFSET_LOW, OFFSET_HIGH = np.array([-0.1, -0.15, -0.25]), np.array([0.35, 0.3, 0.25])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--targets", type=int, default=200)
    parser.add_argument("--seed", type=int, default=2026)
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args()

    robot = tq.Robot.from_example("talos")
    cfg = tq.Configuration(robot)
    soles = [tq.FrameTask(f, name=f) for f in SOLES]
    for sole in soles:
        sole.set_target_from_configuration(cfg)
    left = cfg.get_transform_frame_to_world(SOLES[0]).translation
    right = cfg.get_transform_frame_to_world(SOLES[1]).translation
    # The support box of the scenario tasks/talos_whole_body.py (soles ±0.1 m in x, 3 cm margin).
    lower = np.array([min(left[0], right[0]) - 0.07, right[1] + 0.03, -np.inf])
    upper = np.array([max(left[0], right[0]) + 0.07, left[1] - 0.03, np.inf])
    box = tq.ComBoxTask(lower, upper, gain=1.0, name="com box")
    hand = tq.FrameTask(HAND, orientation_cost=0.0, name="left hand")
    posture = tq.PostureTask(cost=1e-2, gain=0.1)
    start = cfg.get_transform_frame_to_world(HAND)
    rng = np.random.default_rng(args.seed)
    offsets = rng.uniform(OFFSET_LOW, OFFSET_HIGH, size=(args.targets, 3))

    data = robot.model.createData()
    records = []
    for k, offset in enumerate(offsets):
        hand.set_target(pin.SE3(start.rotation, start.translation + offset))
        t0 = time.perf_counter()
        res = ik.solve(
            robot, [[box], [hand], [posture]], constraints=soles, levels=2, seed=k,
            restart_spread=0.2, tolerances={s.name: 1e-6 for s in soles},
        )  # fmt: skip
        ms = (time.perf_counter() - t0) * 1e3
        pin.framesForwardKinematics(robot.model, data, res.q)
        drift = max(
            np.linalg.norm(s.target.actInv(data.oMf[robot.model.getFrameId(s.frame)]).translation)
            for s in soles
        )
        com = pin.centerOfMass(robot.model, data, res.q)
        excess = float(np.max(np.concatenate([lower[:2] - com[:2], com[:2] - upper[:2], [0.0]])))
        hand_err = np.linalg.norm(
            data.oMf[robot.model.getFrameId(HAND)].translation - hand.target.translation
        )
        records.append((res.success, hand_err, res.iterations, res.restarts, ms, drift, excess))
    rec = np.array(records, dtype=float)
    ok = rec[:, 0] > 0
    summary = {
        "success_rate": float(ok.mean()),
        "failures": int((~ok).sum()),
        "hand_error_max_successes_m": float(rec[ok, 1].max()) if ok.any() else None,
        "median_iterations": float(np.median(rec[:, 2])),
        "mean_restarts": float(rec[:, 3].mean()),
        "ms_per_solve_median": float(np.median(rec[:, 4])),
        "ms_per_solve_mean": float(rec[:, 4].mean()),
        "worst_sole_drift_m": float(rec[:, 5].max()),
        "worst_com_box_excess_m": float(rec[:, 6].max()),
        "failed_target_offsets_m": offsets[~ok].tolist(),
    }
    info = machine()
    md = "\n".join([
        f"# Talos one-hand reach, soles hard, CoM in its box: {args.targets} targets",
        "",
        "Left-gripper position targets at start + uniform offsets in "
        f"[{OFFSET_LOW.tolist()}, {OFFSET_HIGH.tolist()}] m (seed {args.seed}), not known "
        "in advance to be reachable with the feet fixed and the CoM in its box. Soles: hard "
        "constraints, tolerance 1e-6 m / 1e-6 rad; CoM box level 1; hand level 2 (1e-4 m); "
        "posture level 3. Restarts near the start (restart_spread 0.2), budget 200 iterations.",
        "",
        "| success | failures | median iterations | mean restarts | ms per solve (median / mean) "
        "| worst sole drift | worst CoM box excess |",
        "|---|---|---|---|---|---|---|",
        f"| {100 * summary['success_rate']:.1f} % | {summary['failures']} | "
        f"{summary['median_iterations']:.0f} | {summary['mean_restarts']:.2f} | "
        f"{summary['ms_per_solve_median']:.1f} / {summary['ms_per_solve_mean']:.1f} | "
        f"{summary['worst_sole_drift_m']:.2e} m | {summary['worst_com_box_excess_m']:.2e} m |",
        "",
        "Drift and excess are measured by FK at every returned configuration, failures "
        f"included. Machine: {info['cpus']} CPUs shared, load average at start "
        f"{info['load_average_at_start'][0]:.2f}; {info['date_utc']} UTC. Command: "
        f"`python benchmarks/ik_talos.py --targets {args.targets}`.",
        "",
    ])  # fmt: skip
    if not args.no_write:
        write("ik_talos", {"machine": info, "targets": args.targets, "seed": args.seed,
                           "results": summary}, md)  # fmt: skip
    else:
        print(md)


if __name__ == "__main__":
    main()
