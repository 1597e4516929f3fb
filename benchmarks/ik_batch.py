"""taskqp.ik.solve_batch on 1000 Panda targets: 1 worker vs 2 (processes), optionally Ray.

Rounds alternate the order (1 then 2 workers, then 2 then 1, ...); the speed-up is the
ratio of medians. The results of every run are checked identical to the first.

On a machine shared with other jobs two workers may not get two cores: before each
round, a control times the same split on work that needs no GIL and no Python (SHA-256
of 1 MiB blocks, 1 thread vs 2), and the report gives its speed-up next to the batch's.

    python benchmarks/ik_batch.py --targets 1000 --rounds 3 [--ray] [--engine threads]
"""

from __future__ import annotations

import argparse
import hashlib
import os
import threading
import time

import numpy as np
from ik_common import machine, reachable_targets, write

import taskqp as tq
from taskqp import ik

FRAME = "panda_hand"


def control_speedup(seconds: float = 0.1) -> float:
    """How much faster 2 threads hash than 1, now: the cores the machine gives two workers."""
    block = os.urandom(1 << 20)

    def work(n: int) -> None:
        for _ in range(n):
            hashlib.sha256(block).digest()  # releases the GIL on blocks this large

    t0 = time.perf_counter()
    work(4)
    n = max(2, int(seconds / max((time.perf_counter() - t0) / 4, 1e-6)) // 2 * 2)
    t0 = time.perf_counter()
    work(n)
    one = time.perf_counter() - t0
    threads = [threading.Thread(target=work, args=(n // 2,)) for _ in range(2)]
    t0 = time.perf_counter()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return one / (time.perf_counter() - t0)


def gil_share(robot: tq.Robot, poses: list, seed: int) -> tuple[float, float]:
    """CPU µs per target of a one-worker batch, and of that the part inside the compiled
    IK loop's call (the GIL released): timed around each call, in this thread."""
    from taskqp.formulations.compiled import _Compiled

    inside = [0.0]
    bound = _Compiled.step_for_loop

    class Timed:
        def __init__(self, step: object) -> None:
            self.step = step

        def _timed(self, name: str, args: tuple) -> object:
            t0 = time.thread_time()
            try:
                return getattr(self.step, name)(*args)
            finally:
                inside[0] += time.thread_time() - t0

        def ik(self, *args: object) -> object:
            return self._timed("ik", args)

        def ik_seeded(self, *args: object) -> object:
            return self._timed("ik_seeded", args)

    def timed(self: _Compiled, cfg: object, dt: float) -> object:
        step = bound(self, cfg, dt)
        return None if step is None else Timed(step)

    stack = [[tq.FrameTask(FRAME)]]
    _Compiled.step_for_loop = timed  # type: ignore[method-assign]
    try:
        t0 = time.thread_time()
        ik.solve_batch(robot, stack, poses, q_init="random", seed=seed, workers=1)
        total = time.thread_time() - t0
    finally:
        _Compiled.step_for_loop = bound  # type: ignore[method-assign]
    return 1e6 * total / len(poses), 1e6 * inside[0] / len(poses)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--targets", type=int, default=1000)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--seed", type=int, default=2026)
    parser.add_argument("--ray", action="store_true", help="also time engine='ray' (2 CPUs)")
    parser.add_argument(
        "--engine", choices=("process", "threads"), default="process",
        help="engine of the 2-worker runs (threads: one process, the GIL released by the "
        "compiled IK loop)",
    )  # fmt: skip
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args()
    robot = tq.Robot.from_example("panda")
    poses, _, _ = reachable_targets(robot, FRAME, args.targets, args.seed)
    stack = [[tq.FrameTask(FRAME)]]

    cpu: dict[str, list[float]] = {"1 worker": [], "2 workers": []}

    def run(workers: int, engine: str = "process") -> tuple[float, ik.BatchResult]:
        t0, c0 = time.perf_counter(), os.times()
        out = ik.solve_batch(
            robot, stack, poses, q_init="random", seed=args.seed, workers=workers, engine=engine
        )
        c1 = os.times()
        if engine in ("process", "threads"):  # CPU seconds of this process and its workers
            spent = sum(getattr(c1, f) - getattr(c0, f) for f in
                        ("user", "system", "children_user", "children_system"))  # fmt: skip
            cpu["1 worker" if workers == 1 else "2 workers"].append(spent)
        return time.perf_counter() - t0, out

    times: dict[str, list[float]] = {"1 worker": [], "2 workers": []}
    loads = []
    controls = []
    reference = None
    for r in range(args.rounds):
        controls.append(control_speedup())
        order = [1, 2] if r % 2 == 0 else [2, 1]
        for w in order:
            loads.append(os.getloadavg()[0])
            seconds, out = run(w, args.engine if w == 2 else "process")
            times["1 worker" if w == 1 else "2 workers"].append(seconds)
            if reference is None:
                reference = out
            assert np.array_equal(out.q, reference.q), "results changed with the worker count"
            print(f"round {r}: {w} worker(s) {seconds:.2f} s")
    ray_times = []
    if args.ray:
        import ray

        t0 = time.perf_counter()
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
        startup = time.perf_counter() - t0
        for _ in range(args.rounds):
            seconds, out = run(2, "ray")
            assert np.array_equal(out.q, reference.q), "Ray gave other results"
            ray_times.append(seconds)
            print(f"ray 2 CPUs {seconds:.2f} s")
        ray.shutdown()
    shares = [gil_share(robot, poses, args.seed) for _ in range(args.rounds)]
    med = {k: float(np.median(v)) for k, v in times.items()}
    speedup = med["1 worker"] / med["2 workers"]
    info = machine()
    lines = [
        f"# solve_batch: {args.targets} Panda 6-D targets, 1 vs 2 workers ({args.engine})",
        "",
        f"Random reachable targets and random starts (seed {args.seed}), default solve options; "
        f"{args.rounds} rounds, order alternated. Results identical across worker counts "
        "(checked bit for bit).",
        "",
        "| run | median wall time | all rounds | CPU time (all processes), median |",
        "|---|---|---|---|",
    ]
    for k, v in times.items():
        lines.append(f"| {k} | {med[k]:.2f} s | {', '.join(f'{x:.2f}' for x in v)} | "
                     f"{np.median(cpu[k]):.2f} s |")  # fmt: skip
    if ray_times:
        lines.append(
            f"| Ray, 2 CPUs here (after a {startup:.1f} s start) | {np.median(ray_times):.2f} s | "
            f"{', '.join(f'{x:.2f}' for x in ray_times)} | (in Ray's workers) |"
        )
    lines += [
        "",
        f"**Speed-up, 2 workers over 1: {speedup:.2f}×** (target ≥ 1.7×). Success rate "
        f"{100 * reference.success_rate:.1f} %. Control (GIL-free hashing, 2 threads over 1, "
        f"before each round): {', '.join(f'{x:.2f}' for x in controls)}× (median "
        f"{np.median(controls):.2f}×): the most two workers could gain at the time.",
        "",
        "One worker's CPU time per target, and the part in the compiled IK loop's call "
        "(GIL released; the rest holds it): "
        + ", ".join(f"{t:.0f} µs ({c:.0f} in the loop, {100 * c / t:.0f} %)" for t, c in shares)
        + ". With the GIL held for a share h of a solve, two threads finish at best "
        "min(2, 1/h)× faster.",
        "",
        f"Machine: {info['cpus']} CPUs shared with other jobs; 1-minute load average before each "
        f"run: {', '.join(f'{x:.2f}' for x in loads)}. The CPU time shows the work the two "
        "workers share; with other jobs holding the cores, wall time cannot halve. "
        f"{info['date_utc']} UTC. Command: "
        f"`python benchmarks/ik_batch.py --targets {args.targets} --rounds {args.rounds}"
        + (" --ray" if args.ray else "")
        + (f" --engine {args.engine}" if args.engine != "process" else "")
        + "`.",
        "",
    ]
    name = "ik_batch" if args.engine == "process" else f"ik_batch_{args.engine}"
    if not args.no_write:
        payload = {"machine": info, "loads": loads, "times": times, "cpu_times": cpu,
                   "ray_times": ray_times, "speedup": speedup,
                   "control_speedups": controls,
                   "cpu_us_per_target_and_in_loop": shares}  # fmt: skip
        write(name, payload, "\n".join(lines))
    else:
        print("\n".join(lines))


if __name__ == "__main__":
    main()
