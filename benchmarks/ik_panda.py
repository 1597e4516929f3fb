"""Panda, 6-D hand targets from FK of random q within the limits, random starts.

taskqp.ik.solve with restarts, without restarts, a hand-written Pink loop with the
same iteration budget and the same hard limits (joint limits, 0.5 rad per iteration),
and TRAC-IK (the ``pytracik`` wheel: TRAC-IK over KDL and NLopt, in C++) at its
default 5 ms timeout and at 50 ms, side by side on the same targets from the same
starts. Success is checked by an independent Pinocchio FK: 1e-4 m and 1e-3 rad,
and q within the joint limits; a solver that says it succeeded when that check
fails counts a false success.

    python benchmarks/ik_panda.py                 # 300 targets: results/ik_panda.{md,json}
    python benchmarks/ik_panda.py --quick         # 30 targets, nothing written
"""

from __future__ import annotations

import argparse
import logging
import tempfile
import time

import numpy as np
import pinocchio as pin
from ik_common import machine, pose_errors, reachable_targets, write
from problems import load_robot

import taskqp as tq
from taskqp import ik

FRAME = "panda_hand"
TOL_POS, TOL_ROT = 1e-4, 1e-3
BUDGET = 200
MAX_STEP = 0.5  # rad per iteration, both contenders
LIMIT_GAIN = 0.9
LIMIT_TOL = 1e-6  # rad: "within the limits", the step benchmarks' tolerance (and Pink's)
TRACIK_BASE = "panda_link0"
TRACIK_EPSILON = 1e-5  # TRAC-IK's default error bound
TRACIK_TIMEOUTS = (0.005, 0.05)  # s: its default, and ten times it


def taskqp_solver(robot, **options):
    task = tq.FrameTask(FRAME)

    def one(k, pose, q0):
        task.set_target(pose)
        res = ik.solve(
            robot, [[task]], q0, seed=k, max_iterations=BUDGET, tolerance=(TOL_POS, TOL_ROT),
            max_step=MAX_STEP, limit_gain=LIMIT_GAIN, **options,
        )  # fmt: skip
        return res.q, res.iterations, res.restarts, bool(res.success)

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
        converged = False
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
                converged = True  # the loop's own claim, checked again by the harness
                break
        return cfg.q.copy(), it, 0, converged  # Pink has no restarts

    return one


def tracik_available() -> tuple[bool, str]:
    try:
        import trac_ik  # noqa: F401
    except ImportError as exc:
        return False, str(exc)
    return True, ""


def tracik_solver(robot, timeout: float):
    """TRAC-IK on the same URDF (fingers fixed), with Pinocchio's joint limits.

    pytracik reads every joint limit of example-robot-data's Panda URDF as 0 (one
    upper limit aside), so the limits are passed to it explicitly. Its FK is checked
    against Pinocchio's once here: the two must describe the same chain.
    """
    from trac_ik import TracIK
    from urdf_models import robot_urdf

    with tempfile.NamedTemporaryFile("w", suffix=".urdf", delete=False) as f:
        f.write(robot_urdf("panda").urdf)
    solver = TracIK(TRACIK_BASE, FRAME, f.name, timeout=timeout, epsilon=TRACIK_EPSILON)
    model = robot.model
    if solver.dof != model.nq:
        raise RuntimeError(f"TRAC-IK's chain has {solver.dof} joints, Pinocchio's {model.nq}")
    solver.joint_limits = (model.lowerPositionLimit.copy(), model.upperPositionLimit.copy())
    lo, hi = solver.joint_limits
    assert np.array_equal(lo, model.lowerPositionLimit), "TRAC-IK did not take the limits"
    assert np.array_equal(hi, model.upperPositionLimit), "TRAC-IK did not take the limits"
    data = model.createData()
    q = pin.randomConfiguration(model)
    pin.framesForwardKinematics(model, data, q)
    pos, rot = solver.fk(q)
    hand = data.oMf[model.getFrameId(FRAME)]
    gap = max(np.abs(pos - hand.translation).max(), np.abs(rot - hand.rotation).max())
    if gap > 1e-9:
        raise RuntimeError(f"TRAC-IK's FK differs from Pinocchio's by {gap:.1e}")

    def one(k, pose, q0):
        sol = solver.ik(pose.translation, pose.rotation, q0)
        if sol is None:  # TRAC-IK found nothing within its timeout: the start is returned
            return q0.copy(), 0, 0, False
        return np.asarray(sol, dtype=float), 0, 0, True

    return one


def run_interleaved(contenders, poses, starts):
    """Each target by every contender in turn (order rotated), so load spikes hit all alike.

    A contender that raises fails that target (counted under ``errors``), as in a
    user's loop; the others go on.
    """
    names = list(contenders)
    runs = {n: [] for n in names}
    for k, (pose, q0) in enumerate(zip(poses, starts, strict=True)):
        shift = k % len(names)
        for name in names[shift:] + names[:shift]:
            t0 = time.perf_counter()
            try:
                q, its, restarts, claimed = contenders[name](k, pose, q0)
                error = None
            except Exception as exc:  # counted and reported, never hidden
                q, its, restarts, claimed, error = q0.copy(), 0, 0, False, repr(exc)[:200]
            runs[name].append((q, its, time.perf_counter() - t0, restarts, claimed, error))
    return runs


def limit_excess(robot, q) -> float:
    """How far (rad) ``q`` is beyond the nearest joint limit; 0 within them."""
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    return float(max(0.0, np.max(lo - q), np.max(q - hi)))


def wrapped(robot, q) -> np.ndarray:
    """``q`` with each joint moved by a multiple of 2π towards the middle of its range.

    Every Panda joint is revolute, so the pose is the same; TRAC-IK can answer a
    joint 2π away from its range, which a user would have to wrap back.
    """
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    return q - 2 * np.pi * np.round((q - (lo + hi) / 2) / (2 * np.pi))


def summarise(robot, poses, runs):
    ok, within, inside_wrapped = [], [], []
    for (q, *_), pose in zip(runs, poses, strict=True):
        p, r = pose_errors(robot, FRAME, q, pose)
        inside = limit_excess(robot, q) <= LIMIT_TOL
        within.append(inside)
        inside_wrapped.append(limit_excess(robot, wrapped(robot, q)) <= LIMIT_TOL)
        ok.append(p <= TOL_POS and r <= TOL_ROT and inside)
    ok, within, inside_wrapped = np.array(ok), np.array(within), np.array(inside_wrapped)
    its = np.array([r[1] for r in runs])
    ms = np.array([r[2] for r in runs]) * 1e3
    restarts = np.array([r[3] for r in runs])
    claimed = np.array([r[4] for r in runs])
    errors = [r[5] for r in runs if r[5] is not None]
    return {
        "success_rate": float(ok.mean()),
        "failures": int((~ok).sum()),
        "claimed_successes": int(claimed.sum()),
        "false_successes": int((claimed & ~ok).sum()),
        "limit_violations": int((~within).sum()),
        "limit_violations_inside_mod_2pi": int((~within & inside_wrapped).sum()),
        "errors": len(errors),
        "first_errors": errors[:3],
        "median_iterations": float(np.median(its)),
        "median_iterations_successful": float(np.median(its[ok])) if ok.any() else None,
        "ms_per_solve_mean": float(ms.mean()),
        "ms_per_solve_median": float(np.median(ms)),
        "ms_per_solve_p95": float(np.percentile(ms, 95)),
        "mean_restarts": float(restarts.mean()),
    }


TASKQP = "taskqp.ik.solve, restarts (max 20)"
TRACIK_REFERENCE = "TRAC-IK, 50 ms timeout"


def targets(rows: dict) -> list[dict]:
    """taskqp with restarts against TRAC-IK at 50 ms: success, false successes, median time."""
    mine, ref = rows.get(TASKQP), rows.get(TRACIK_REFERENCE)
    if mine is None or ref is None:
        return []
    ratio = mine["ms_per_solve_median"] / ref["ms_per_solve_median"]
    return [
        {
            "target": f"success ≥ {TRACIK_REFERENCE}'s ({100 * ref['success_rate']:.1f} %)",
            "value": f"{100 * mine['success_rate']:.1f} %",
            "met": mine["success_rate"] >= ref["success_rate"],
        },
        {
            "target": "no false success",
            "value": str(mine["false_successes"]),
            "met": mine["false_successes"] == 0,
        },
        {
            "target": f"median time ≤ {TRACIK_REFERENCE}'s",
            "value": f"{ratio:.2f}×",
            "met": ratio <= 1.0,
        },
        {
            "target": "stretch: median time ≤ 0.25× TRAC-IK's",
            "value": f"{ratio:.2f}×",
            "met": ratio <= 0.25,
        },
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--targets", type=int, default=300)
    parser.add_argument("--seed", type=int, default=2026)
    parser.add_argument("--quick", action="store_true", help="30 targets, nothing written")
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args()
    if args.quick:
        args.targets, args.no_write = min(args.targets, 30), True
    logging.disable(logging.WARNING)  # Pink logs each q it finds a hair (1e-6 rad) past a limit
    robot = load_robot("panda")
    poses, _, starts = reachable_targets(robot, FRAME, args.targets, args.seed)
    contenders = {
        "taskqp.ik.solve, restarts (max 20)": taskqp_solver(robot),
        "taskqp.ik.solve, no restarts": taskqp_solver(robot, max_restarts=0),
        "taskqp.ik.solve, Python loop, restarts (max 20)": taskqp_solver(robot, loop="python"),
        "Pink loop (quadprog), no restarts": pink_solver(robot),
        "Pink loop (daqp), no restarts": pink_solver(robot, "daqp"),
    }
    has_tracik, why = tracik_available()
    if has_tracik:
        for timeout in TRACIK_TIMEOUTS:
            contenders[f"TRAC-IK, {timeout * 1e3:g} ms timeout"] = tracik_solver(robot, timeout)
    else:
        print(
            f"note: TRAC-IK is not importable ({why}; `pip install pytracik`): running without it"
        )
    runs = run_interleaved(contenders, poses, starts)
    rows = {}
    for name in contenders:
        rows[name] = summarise(robot, poses, runs[name])
        print(name, rows[name])
    info = machine()
    command = "python benchmarks/ik_panda.py" + (
        " --quick" if args.quick else f" --targets {args.targets}" if args.targets != 300 else ""
    )
    tracik_note = (
        f"TRAC-IK (pytracik {info['pytracik']}, solve type Speed, epsilon "
        f"{TRACIK_EPSILON:g}) on the same URDF from `{TRACIK_BASE}` to `{FRAME}`, Pinocchio's "
        "joint limits passed to it (it reads the URDF's as 0), at the given timeout; its own "
        "random restarts inside the timeout are not seeded. A TRAC-IK call that finds nothing "
        "returns the start, which then fails the check."
        if has_tracik
        else f"TRAC-IK was not importable ({why}): not in this run."
    )
    md = [
        f"# Panda IK to convergence: {args.targets} random reachable 6-D targets",
        "",
        f"Targets: `{FRAME}` poses by FK of q uniform within the limits; starts uniform within "
        f"the limits (seed {args.seed}), the same for every contender. Success: position ≤ "
        f"{TOL_POS:g} m, rotation angle ≤ {TOL_ROT:g} rad and q within the joint limits (to "
        f"{LIMIT_TOL:g} rad), measured by an independent Pinocchio FK; a false success is a "
        "solver saying it succeeded when that check fails. taskqp and Pink: budget "
        f"{BUDGET} velocity solves per target, hard joint limits (gain {LIMIT_GAIN}) and at "
        f"most {MAX_STEP} rad per joint per iteration; taskqp lexicographic on its default "
        f"path ({info['taskqp_path']['path']}), Pink's QP (its default damping 1e-12) on "
        "quadprog and on daqp. A Pink step whose QP finds no solution (`NoSolutionFound`: "
        "daqp on the nearly singular Hessian of a 6-row task on 7 joints) ends that target as "
        f"a failure, as a user's loop would. {tracik_note} Contenders are interleaved target "
        "by target (order rotated) in one process.",
        "",
        "| contender | success | failures | false successes | q beyond a limit | errors "
        "| median iterations | median iterations (successes) "
        "| ms per solve (mean) | ms per solve (median) | ms per solve (p95) | mean restarts |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, r in rows.items():
        med_ok = r["median_iterations_successful"]
        tracik = name.startswith("TRAC-IK")
        its = "—" if tracik else f"{r['median_iterations']:.0f}"
        its_ok = "—" if tracik or med_ok is None else f"{med_ok:.0f}"
        restarts = "—" if tracik else f"{r['mean_restarts']:.2f}"
        beyond = str(r["limit_violations"])
        if r["limit_violations_inside_mod_2pi"]:
            beyond += f" ({r['limit_violations_inside_mod_2pi']} inside mod 2π)"
        md.append(
            f"| {name} | {100 * r['success_rate']:.1f} % | {r['failures']} | "
            f"{r['false_successes']} | {beyond} | {r['errors']} | "
            f"{its} | {its_ok} | "
            f"{r['ms_per_solve_mean']:.2f} | {r['ms_per_solve_median']:.2f} | "
            f"{r['ms_per_solve_p95']:.2f} | {restarts} |"
        )
    goal = targets(rows)
    if goal:
        md += [
            "",
            f"Targets for `{TASKQP}`:",
            "",
            "| target | measured | met |",
            "|---|---:|:---:|",
        ]
        md += [f"| {t['target']} | {t['value']} | {'pass' if t['met'] else '**miss**'} |"
               for t in goal]  # fmt: skip
    md += [
        "",
        "A q beyond a limit fails the check even when the pose is right: the joint values "
        "returned must be usable as they are. 'inside mod 2π': the same answer with a joint "
        "moved by a multiple of 2π (the same pose, every Panda joint is revolute) is within "
        "the limits.",
        "",
        f"Machine: {info['cpus']} CPUs shared with other jobs, load average at start "
        f"{info['load_average_at_start'][0]:.2f}; pin {info['pinocchio']}, taskqp "
        f"{info['taskqp_commit']}; {info['date_utc']} UTC. Command: `{command}`.",
        "",
    ]
    if not args.no_write:
        write("ik_panda", {"machine": info, "targets": args.targets, "seed": args.seed,
                           "results": rows, "goals": goal}, "\n".join(md))  # fmt: skip
    else:
        print("\n".join(md))


if __name__ == "__main__":
    main()
