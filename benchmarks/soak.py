"""Soak: many control steps of the Talos whole-body scenario, counting what must never happen.

The scenario is ``tasks/talos_whole_body.py`` (both soles as hard constraints,
CoM box, both hands on moving circles, torso, posture + joint-limit cost; hard
joint position and velocity limits). Per backend, it runs the closed loop
``v = solver.solve(cfg, dt); cfg.integrate_inplace(v, dt)`` and counts:

- non-finite velocities (there must be none);
- hard-limit violations: ``v`` outside the velocity box of the limits at that
  step by more than the backend's tolerance (relative to ``1 + |v|∞``), and
  ``q`` outside the model's position limits after integration (beyond 1e-9 rad);
- solver failures (any ``TaskqpError`` from ``solve``; the step is then skipped,
  ``v = 0``, as a controller holding still would do);
- the soles' maximal drift from their initial pose (m and rad);
- memory: resident set size (``/proc/self/statm``) and, with ``--tracemalloc``,
  the Python heap, sampled after warm-up, at the middle and at the end.

Not run in CI. Example::

    python benchmarks/soak.py --steps 100000 --solver daqp
    python benchmarks/soak.py --steps 20000 --solver daqp proxqp osqp quadprog --method weighted
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import sys
import time
import tracemalloc
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

import taskqp as tq
from taskqp.exceptions import TaskqpError
from taskqp.limits import ConfigurationLimit, VelocityLimit, velocity_box
from taskqp.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "tasks" / "talos_whole_body.py"
SOLES = ("left_sole_link", "right_sole_link")
#: Position limits may be overshot by this much (rad or m) after integration.
Q_TOLERANCE = 1e-9


def rss_mib() -> float:
    """Resident set size of this process (MiB)."""
    with open("/proc/self/statm") as f:
        pages = int(f.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


@dataclass
class SoakResult:
    solver: str
    method: str
    steps: int
    seconds: float = 0.0
    nan_velocities: int = 0
    velocity_box_violations: int = 0
    worst_box_excess: float = 0.0
    position_limit_violations: int = 0
    worst_position_excess: float = 0.0
    solver_failures: int = 0
    failure_messages: list[str] = field(default_factory=list)
    max_sole_drift_m: float = 0.0
    max_sole_drift_rad: float = 0.0
    max_hand_error_m: float = 0.0
    fast_path: bool = True
    qp_calls: int = 0
    steps_with_qp: int = 0
    rss_mib: dict[str, float] = field(default_factory=dict)
    python_heap_mib: dict[str, float] = field(default_factory=dict)

    @property
    def clean(self) -> bool:
        return (
            self.nan_velocities == 0
            and self.velocity_box_violations == 0
            and self.position_limit_violations == 0
            and self.solver_failures == 0
            and self.max_sole_drift_m < 1e-6
        )


def soak(
    solver_name: str, method: str, steps: int, use_tracemalloc: bool, fast_path: bool = True
) -> SoakResult:
    scenario = load_scenario(SCENARIO)
    limits = list(scenario.limits) or [ConfigurationLimit(gain=0.5), VelocityLimit()]
    solver = tq.Solver(
        scenario.stack,
        method=method,
        solver=solver_name,
        limits=limits,
        constraints=list(scenario.constraints),
        **{**scenario.options, "fast_path": fast_path},
    )
    backend = solver.backend
    cfg = scenario.initial_configuration()
    model = scenario.robot.model
    dt = scenario.dt
    sole0 = {f: cfg.get_transform_frame_to_world(f).copy() for f in SOLES}
    hands = [t for level in scenario.stack for t in level.tasks if t.name.endswith("hand")]
    q_lo, q_hi = model.lowerPositionLimit, model.upperPositionLimit
    bounded = np.isfinite(q_lo) & np.isfinite(q_hi)
    bounded[:7] = False  # free flyer
    out = SoakResult(backend.name, method, steps, fast_path=fast_path)
    box_tol = max(1e-9, 10 * backend.tolerance)
    marks = {"warm-up": min(1000, steps // 10), "middle": steps // 2, "end": steps - 1}
    if use_tracemalloc:
        tracemalloc.start()
    start = time.perf_counter()
    for k in range(steps):
        t = k * dt
        if scenario.update is not None:
            scenario.update(t, cfg)
        try:
            v = solver.solve(cfg, dt)
        except TaskqpError as exc:
            out.solver_failures += 1
            if len(out.failure_messages) < 5:
                out.failure_messages.append(f"step {k}: {type(exc).__name__}: {exc}")
            v = np.zeros(model.nv)
        else:
            calls = getattr(solver.last_result, "qp_calls", 0)
            out.qp_calls += calls
            out.steps_with_qp += calls > 0
        if not np.all(np.isfinite(v)):
            out.nan_velocities += 1
            v = np.zeros(model.nv)
        box = velocity_box(limits, cfg, dt)
        excess = max(float(np.max(box.lower - v)), float(np.max(v - box.upper)), 0.0)
        if excess > box_tol * (1.0 + float(np.max(np.abs(v)))):
            out.velocity_box_violations += 1
        out.worst_box_excess = max(out.worst_box_excess, excess)
        cfg.integrate_inplace(v, dt)
        q = cfg.q
        q_excess = max(
            float(np.max((q_lo - q)[bounded], initial=0.0)),
            float(np.max((q - q_hi)[bounded], initial=0.0)),
        )
        if q_excess > Q_TOLERANCE:
            out.position_limit_violations += 1
        out.worst_position_excess = max(out.worst_position_excess, q_excess)
        for f in SOLES:
            err = pin.log6(sole0[f].actInv(cfg.get_transform_frame_to_world(f))).vector
            out.max_sole_drift_m = max(out.max_sole_drift_m, float(np.linalg.norm(err[:3])))
            out.max_sole_drift_rad = max(out.max_sole_drift_rad, float(np.linalg.norm(err[3:])))
        if k > marks["warm-up"]:
            for hand in hands:
                p = cfg.get_transform_frame_to_world(hand.frame).translation
                err_m = float(np.linalg.norm(p - hand.target.translation))
                out.max_hand_error_m = max(out.max_hand_error_m, err_m)
        for label, at in marks.items():
            if k == at:
                gc.collect()
                out.rss_mib[label] = round(rss_mib(), 2)
                if use_tracemalloc:
                    out.python_heap_mib[label] = round(
                        tracemalloc.get_traced_memory()[0] / 2**20, 3
                    )
        if k and k % 10_000 == 0:
            rate = k / (time.perf_counter() - start)
            print(f"  [{backend.name}] step {k}/{steps} ({rate:.0f} steps/s)", file=sys.stderr)
    out.seconds = time.perf_counter() - start
    if use_tracemalloc:
        tracemalloc.stop()
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=100_000)
    parser.add_argument("--solver", nargs="+", default=["daqp"], help="backend names")
    parser.add_argument("--method", default="lexicographic", choices=["lexicographic", "weighted"])
    parser.add_argument(
        "--no-fast-path",
        action="store_true",
        help="make the backend solve every level (default: closed-form steps when they fit)",
    )
    parser.add_argument("--tracemalloc", action="store_true", help="also sample the Python heap")
    parser.add_argument("--json", type=Path, help="write the results to this file")
    args = parser.parse_args()
    results = []
    for name in args.solver:
        res = soak(name, args.method, args.steps, args.tracemalloc, not args.no_fast_path)
        results.append(res)
        print(
            f"{res.solver:10s} {res.method:13s} fast_path={res.fast_path} "
            f"{res.steps} steps in {res.seconds:.0f} s "
            f"({res.steps / res.seconds:.0f} steps/s; QP calls {res.qp_calls} in "
            f"{res.steps_with_qp} steps): NaN {res.nan_velocities}, "
            f"box violations {res.velocity_box_violations} (worst {res.worst_box_excess:.2e}), "
            f"q-limit violations {res.position_limit_violations} "
            f"(worst {res.worst_position_excess:.2e}), failures {res.solver_failures}, "
            f"sole drift {res.max_sole_drift_m:.2e} m / {res.max_sole_drift_rad:.2e} rad, "
            f"hand error <= {res.max_hand_error_m * 1e3:.2f} mm, RSS MiB {res.rss_mib}"
            + (f", heap MiB {res.python_heap_mib}" if res.python_heap_mib else "")
            + ("" if res.clean else "  <-- NOT CLEAN")
        )
        for msg in res.failure_messages:
            print("   ", msg)
    if args.json:
        args.json.write_text(
            json.dumps([asdict(r) | {"clean": r.clean} for r in results], indent=1)
        )
    return 0 if all(r.clean for r in results) else 1


if __name__ == "__main__":
    raise SystemExit(main())
