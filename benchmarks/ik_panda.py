"""Panda, 6-D hand targets from FK of random q within the limits, random starts.

taskqp.ik.solve with restarts, without restarts, and a hand-written Pink loop with the
same iteration budget and the same hard limits (joint limits, 0.5 rad per iteration),
side by side: success at 1e-4 m / 1e-3 rad (checked by an independent FK), median
iterations, ms per solve.

    python benchmarks/ik_panda.py --targets 1000          # writes results/ik_panda.{md,json}
"""

from __future__ import annotations

import argparse
import logging
import time

import numpy as np
import pinocchio as pin
from ik_common import machine, pose_errors, reachable_targets, write

import taskqp as tq
from taskqp import ik

FRAME = "panda_hand"
TOL_POS, TOL_ROT = 1e-4, 1e-3
BUDGET = 200
MAX_STEP = 0.5  # rad per iteration, both contenders
LIMIT_GAIN = 0.9


def taskqp_solver(robot, **options):
    task = tq.FrameTask(FRAME)

    def one(k, pose, q0):
        task.set_target(pose)
        res = ik.solve(
            robot, [[task]], q0, seed=k, max_iterations=BUDGET, tolerance=(TOL_POS, TOL_ROT),
            max_step=MAX_STEP, limit_gain=LIMIT_GAIN, **options,
        )  # fmt: skip
        return res.q, res.iterations, res.restarts

    return one


def pink_solver(robot, solver="quadprog"):
    """What a user writes around Pink: step until the pose is within tolerance, or give up."""
    import pink
    from pink.exceptions import PinkError
    from pink.limits import ConfigurationLimit, VelocityLimit
    from pink.tasks import FrameTask

    model = pin.Model(robot.model)
    model.velocityLimit[:] = MAX_STEP  # with dt = 1 s: at most MAX_STEP rad per iteration
    data = model.createData()
    fid = model.getFrameId(FRAME)
    limits = [ConfigurationLimit(model, config_limit_gain=LIMIT_GAIN), VelocityLimit(model)]
    task = FrameTask(FRAME, position_cost=1.0, orientation_cost=1.0, gain=1.0)

    def one(k, pose, q0):
        task.set_target(pose)
        cfg = pink.Configuration(model, data, q0.copy())
        it = 0
        while it < BUDGET:
            it += 1
            try:
                v = pink.solve_ik(cfg, [task], 1.0, solver=solver, limits=limits,
                                  safety_break=False)  # fmt: skip
            except PinkError:  # the QP found no solution: this target fails
                break
            cfg.integrate_inplace(v, 1.0)
            err = pose.actInv(cfg.data.oMf[fid])
            angle = np.arccos(np.clip((np.trace(err.rotation) - 1.0) / 2.0, -1.0, 1.0))
            if np.linalg.norm(err.translation) <= TOL_POS and angle <= TOL_ROT:
                break
        return cfg.q.copy(), it, 0  # Pink has no restarts

    return one


def run_interleaved(contenders, poses, starts):
    """Each target by every contender in turn (order rotated), so load spikes hit all alike."""
    names = list(contenders)
    runs = {n: [] for n in names}
    for k, (pose, q0) in enumerate(zip(poses, starts, strict=True)):
        shift = k % len(names)
        for name in names[shift:] + names[:shift]:
            t0 = time.perf_counter()
            q, its, restarts = contenders[name](k, pose, q0)
            runs[name].append((q, its, time.perf_counter() - t0, restarts))
    return runs


def summarise(robot, poses, runs):
    ok = []
    for (q, *_), pose in zip(runs, poses, strict=True):
        p, r = pose_errors(robot, FRAME, q, pose)
        ok.append(p <= TOL_POS and r <= TOL_ROT)
    ok = np.array(ok)
    its = np.array([r[1] for r in runs])
    ms = np.array([r[2] for r in runs]) * 1e3
    restarts = np.array([r[3] for r in runs])
    return {
        "success_rate": float(ok.mean()),
        "failures": int((~ok).sum()),
        "median_iterations": float(np.median(its)),
        "median_iterations_successful": float(np.median(its[ok])) if ok.any() else None,
        "ms_per_solve_mean": float(ms.mean()),
        "ms_per_solve_median": float(np.median(ms)),
        "mean_restarts": float(restarts.mean()),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--targets", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=2026)
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args()
    logging.disable(logging.WARNING)  # Pink logs each q it finds a hair (1e-6 rad) past a limit
    robot = tq.Robot.from_example("panda")
    poses, _, starts = reachable_targets(robot, FRAME, args.targets, args.seed)
    contenders = {
        "taskqp.ik.solve, restarts (max 20)": taskqp_solver(robot),
        "taskqp.ik.solve, no restarts": taskqp_solver(robot, max_restarts=0),
        "Pink loop (quadprog), no restarts": pink_solver(robot),
        "Pink loop (daqp), no restarts": pink_solver(robot, "daqp"),
    }
    runs = run_interleaved(contenders, poses, starts)
    rows = {}
    for name in contenders:
        rows[name] = summarise(robot, poses, runs[name])
        print(name, rows[name])
    info = machine()
    md = [
        f"# Panda IK to convergence: {args.targets} random reachable 6-D targets",
        "",
        f"Targets: `{FRAME}` poses by FK of q uniform within the limits; starts uniform within "
        f"the limits (seed {args.seed}). Success: position ≤ {TOL_POS:g} m and rotation angle "
        f"≤ {TOL_ROT:g} rad, measured by an independent FK. Budget {BUDGET} velocity solves per "
        f"target, hard joint limits (gain {LIMIT_GAIN}) and at most {MAX_STEP} rad per joint per "
        "iteration for every contender; taskqp lexicographic on its compiled kernel, Pink's QP "
        "(its default damping 1e-12) on quadprog and on daqp. A Pink step whose QP finds no "
        "solution (`NoSolutionFound`: daqp on the nearly singular Hessian of a 6-row task on 7 "
        "joints) ends that target as a failure, as a user's loop would. Contenders are "
        "interleaved target by target (order rotated) in one process.",
        "",
        "| contender | success | failures | median iterations | median iterations (successes) "
        "| ms per solve (mean) | ms per solve (median) | mean restarts |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, r in rows.items():
        med_ok = r["median_iterations_successful"]
        md.append(
            f"| {name} | {100 * r['success_rate']:.1f} % | {r['failures']} | "
            f"{r['median_iterations']:.0f} | {med_ok if med_ok is None else f'{med_ok:.0f}'} | "
            f"{r['ms_per_solve_mean']:.2f} | {r['ms_per_solve_median']:.2f} | "
            f"{r['mean_restarts']:.2f} |"
        )
    md += [
        "",
        f"Machine: {info['cpus']} CPUs shared with other jobs, load average at start "
        f"{info['load_average_at_start'][0]:.2f}; {info['date_utc']} UTC. "
        "Command: `python benchmarks/ik_panda.py --targets " + f"{args.targets}`.",
        "",
    ]
    if not args.no_write:
        write("ik_panda", {"machine": info, "targets": args.targets, "seed": args.seed,
                           "results": rows}, "\n".join(md))  # fmt: skip


if __name__ == "__main__":
    main()
