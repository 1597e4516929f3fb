"""What holding the hard soles at the position level costs, and what it buys (Talos).

    python benchmarks/projection_cost.py --drift            # sole drift, projection off vs on
    python benchmarks/projection_cost.py --steps 2000       # step time, interleaved off/on
    python benchmarks/projection_cost.py --scenario-steps 20000   # also over the self-collision run

Three runs step side by side: one with ``project_constraints=False``, one with
the default projection (in C++ where the one-call step is built), and one with
the projection forced onto its Python reference, rotating which goes first at
each step so that the load of a shared machine falls on all alike. A step is
``solve`` and ``integrate_inplace`` (what a control loop pays); the tables give
the median, p95 and p99 of each and the median of the per-step difference.

The hand problem: both soles hard (``constraints=``), the CoM held (level 1),
the left gripper sent to a new target every 40 steps, up to 20 cm from where
it is (gain 0.3 or 1.0, dt 0.01 s), posture last. The drift of a sole is
measured independently of the solver, by forward kinematics: the distance of
its origin from where it started (m) and the angle of its rotation (rad).

The scenario: ``tasks/talos_self_collision.py`` (lexicographic, the kernel),
both soles hard and self-collision avoidance.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pinocchio as pin

import taskqp as tq
from taskqp.problem.projection import ConstraintProjector

ROOT = Path(__file__).resolve().parent.parent
SOLES = ("left_sole_link", "right_sole_link")
HAND = "gripper_left_base_link"
DT = 0.01
#: Steps between two hand targets.
HOLD = 40
#: The projection's tolerance (m, rad); ``--tolerance`` sets it.
TOLERANCE = [tq.ConstraintProjection().tolerance]


class SoleWatch:
    """Worst sole drift from the initial poses (m, rad), by forward kinematics."""

    def __init__(self, cfg: tq.Configuration) -> None:
        self.start = [cfg.get_transform_frame_to_world(f) for f in SOLES]
        self.worst_m = 0.0
        self.worst_rad = 0.0

    def __call__(self, cfg: tq.Configuration) -> tuple[float, float]:
        step_m = step_rad = 0.0
        for frame, pose in zip(SOLES, self.start, strict=True):
            now = cfg.get_transform_frame_to_world(frame)
            step_m = max(step_m, float(np.linalg.norm(now.translation - pose.translation)))
            step_rad = max(
                step_rad, float(np.linalg.norm(pin.log3(pose.rotation.T @ now.rotation)))
            )
        self.worst_m = max(self.worst_m, step_m)
        self.worst_rad = max(self.worst_rad, step_rad)
        return step_m, step_rad


def hand_problem(
    robot: tq.Robot,
    gain: float,
    project: bool,
    reach: float = 0.2,
    seed: int = 0,
    first: float | None = None,
) -> tuple[tq.Configuration, tq.Solver, Callable[[int], None]]:
    """Talos, soles hard, the hand jumping to targets up to ``reach`` m away; ``set_step(k)``.

    The first jump is ``first`` m (default ``reach``) straight ahead; then random ones.
    """
    cfg = tq.Configuration(robot)
    soles = [tq.FrameTask(f, name=f.replace("_link", "")) for f in SOLES]
    for sole in soles:
        sole.set_target_from_configuration(cfg)
    com = tq.ComTask(gain=0.5)
    com.set_target_from_configuration(cfg)
    hand = tq.FrameTask(HAND, position_cost=1.0, orientation_cost=0.0, gain=gain, name="hand")
    posture = tq.PostureTask(cost=0.05, gain=0.1)
    solver = tq.Solver(
        [[com], [hand], [posture]],
        constraints=soles,
        limits=[tq.ConfigurationLimit(), tq.VelocityLimit()],
        project_constraints=tq.ConstraintProjection(TOLERANCE[0]) if project else False,
    )
    home = cfg.get_transform_frame_to_world(HAND)
    rng = np.random.default_rng(seed)
    # The first jump is the largest (straight ahead by ``reach``); then random ones.
    offsets = [np.array([reach if first is None else first, 0.0, 0.0])]
    for _ in range(1000):
        d = rng.normal(size=3)
        offsets.append(reach * rng.uniform(0.5, 1.0) * d / np.linalg.norm(d))

    def set_step(k: int) -> None:
        if k % HOLD == 0:
            target = home.copy()
            target.translation = home.translation + offsets[(k // HOLD) % len(offsets)]
            hand.set_target(target)

    return cfg, solver, set_step


#: Time (µs) of each projection call, by path (True: C++), by the wrapper below.
PROJECTION_US: dict[bool, list[float]] = {True: [], False: []}
_correct = ConstraintProjector.correct


def _timed_correct(self: ConstraintProjector, *args: object, **kwargs: object) -> np.ndarray:
    t0 = time.perf_counter()
    out = _correct(self, *args, **kwargs)  # type: ignore[arg-type]
    PROJECTION_US[self.compiled].append((time.perf_counter() - t0) * 1e6)
    return out


def _python_only(solver: tq.Solver) -> tq.Solver:
    """``solver`` with its projection on the Python reference (the C++ one off)."""
    solver._projector.compiled = False
    return solver


ConstraintProjector.correct = _timed_correct  # type: ignore[method-assign]


def _stats(x: np.ndarray) -> str:
    return " / ".join(f"{np.percentile(x, p):.0f}" for p in (50, 95, 99))


def interleaved(
    runs: list[tuple[tq.Configuration, tq.Solver, Callable[[int], None]]],
    dt: float,
    steps: int,
    watches: list[SoleWatch],
) -> tuple[np.ndarray, list[list[int]]]:
    """Step the runs side by side; times (µs, run x step) and projection iterations per run."""
    times = np.zeros((len(runs), steps))
    iterations: list[list[int]] = [[] for _ in runs]
    for times_of_path in PROJECTION_US.values():
        times_of_path.clear()
    n = len(runs)
    for k in range(steps):
        for j in range(n):
            i = (k + j) % n
            cfg, solver, set_step = runs[i]
            set_step(k)
            t0 = time.perf_counter()
            v = solver.solve(cfg, dt)
            cfg.integrate_inplace(v, dt)
            times[i, k] = (time.perf_counter() - t0) * 1e6
            report = getattr(solver.last_result, "projection", None)
            iterations[i].append(0 if report is None else report.iterations)
            watches[i](cfg)
    return times, iterations


def _table(name: str, times: np.ndarray, iterations: list[list[int]], watches: list) -> None:
    off, on, python = times
    corrected = np.count_nonzero(iterations[1]) / len(iterations[1])

    def extra(t: np.ndarray) -> str:
        d = float(np.median(t - off))
        return f"{d:+.0f} ({100 * d / np.median(off):+.1f} %)"

    def alone(path: bool) -> str:
        inside = np.array(PROJECTION_US[path])
        return f"{_stats(inside)} ({100 * np.median(inside) / np.median(off):.1f} %)"

    print(
        f"| {name} | {_stats(off)} | {_stats(on)} | {extra(on)} | {alone(True)} | "
        f"{_stats(python)} | {extra(python)} | {alone(False)} | {100 * corrected:.0f} % | "
        f"{watches[0].worst_m:.3g} m, {watches[0].worst_rad:.3g} rad | "
        f"{watches[1].worst_m:.3g} m, {watches[1].worst_rad:.3g} rad |"
    )


HEADER = (
    "| problem | step off (µs, median / p95 / p99) | step on, C++ | on − off (median) | "
    "projection alone, C++ (µs; median vs off) | step on, Python | on − off | "
    "projection alone, Python | steps corrected | worst sole drift off | "
    "worst sole drift on (C++) |\n"
    "|---|---|---|---|---|---|---|---|---|---|---|"
)


def hand_rows(steps: int, gains: tuple[float, ...], reach: float) -> None:
    robot = tq.Robot.from_example("talos")
    for gain in gains:
        runs = [hand_problem(robot, gain, project) for project in (False, True, True)]
        runs[2] = (runs[2][0], _python_only(runs[2][1]), runs[2][2])
        watches = [SoleWatch(cfg) for cfg, _, _ in runs]
        for cfg, solver, set_step in runs:  # the first solve builds the layout: not timed
            set_step(0)
            solver.solve(cfg, DT)
        times, its = interleaved(runs, DT, steps, watches)
        _table(f"hand jumps ≤ {reach * 100:.0f} cm, gain {gain}", times, its, watches)


def scenario_row(steps: int) -> None:
    runs = []
    for project in (False, True, True):
        scenario = tq.load_scenario(str(ROOT / "tasks" / "talos_self_collision.py"))
        scenario.options["project_constraints"] = (
            tq.ConstraintProjection(TOLERANCE[0]) if project else False
        )
        ctrl = scenario.make_solver("lexicographic")
        runs.append((scenario.initial_configuration(), ctrl, lambda k: None))
    _python_only(runs[2][1])
    watches = [SoleWatch(cfg) for cfg, _, _ in runs]
    dt = scenario.dt
    for cfg, solver, _ in runs:
        solver.solve(cfg, dt)  # layout and collision scene built: not timed
    times, its = interleaved(runs, dt, steps, watches)
    _table(f"talos_self_collision, {steps} steps", times, its, watches)


def drift(reach: float) -> None:
    """The sole drift of the first hand jump, and the worst over 200 steps, off and on.

    The first jump is straight ahead by 10 cm, then by ``reach``; later ones are
    random, up to ``reach``.
    """
    robot = tq.Robot.from_example("talos")
    print(f"Talos, both soles hard, dt {DT} s; sole drift from its start, by forward kinematics")
    print(
        "| first jump | gain | projection | after the first step | worst over 200 steps "
        "(jumps ≤ 20 cm) | corrections per step (max) |"
    )
    print("|---|---|---|---|---|---|")
    for first in sorted({0.1, reach}):
        for gain in (0.3, 1.0):
            for project in (False, True):
                cfg, solver, set_step = hand_problem(robot, gain, project, reach, first=first)
                watch = SoleWatch(cfg)
                after_first = (0.0, 0.0)
                its = []
                for k in range(200):
                    set_step(k)
                    cfg.integrate_inplace(solver.solve(cfg, DT), DT)
                    now = watch(cfg)
                    report = solver.last_result.projection
                    its.append(0 if report is None else report.iterations)
                    if k == 0:
                        after_first = now
                print(
                    f"| {first * 100:.0f} cm | {gain} | {'on' if project else 'off'} | "
                    f"{after_first[0]:.3g} m, {after_first[1]:.3g} rad | {watch.worst_m:.3g} m, "
                    f"{watch.worst_rad:.3g} rad | {max(its)} |"
                )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--drift", action="store_true", help="sole drift off vs on, and exit")
    parser.add_argument("--steps", type=int, default=2000, help="steps of each hand run")
    parser.add_argument("--reach", type=float, default=0.2, help="largest hand jump (m)")
    parser.add_argument(
        "--scenario-steps", type=int, default=0, help="also time the self-collision scenario"
    )
    parser.add_argument(
        "--tolerance", type=float, default=TOLERANCE[0], help="projection tolerance (m, rad)"
    )
    args = parser.parse_args()
    TOLERANCE[0] = args.tolerance
    if args.drift:
        drift(args.reach)
        return
    print(HEADER)
    hand_rows(args.steps, (0.3, 1.0), args.reach)
    if args.scenario_steps:
        scenario_row(args.scenario_steps)


if __name__ == "__main__":
    main()
