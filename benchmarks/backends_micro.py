"""Micro-benchmark of the QP backends on small dense problems (how the default was chosen).

For each size (n variables, n/4 equalities, n/2 two-sided inequalities, a box
with some bounds active) it times, per backend:

- ``cold``: a fresh backend instance per solve (setup + solve),
- ``warm``: the same slot re-solved on a perturbed problem (update + warm start),

and reports the largest distance to the quadprog solution (exactness).
Medians over the repetitions, in microseconds. Not run in CI.

    /tmp/venv/bin/python benchmarks/backends_micro.py [--reps 200]
"""

from __future__ import annotations

import argparse
import statistics
import time
import warnings

import numpy as np

from taskqp.backends import QP, available_solvers, get_backend


def problem(rng: np.random.Generator, n: int) -> QP:
    m_eq, m_in = max(1, n // 4), max(1, n // 2)
    M = rng.standard_normal((n, n))
    H = M @ M.T / n + 0.1 * np.eye(n)
    x0 = rng.uniform(-0.5, 0.5, n)
    A = rng.standard_normal((m_eq, n))
    C = rng.standard_normal((m_in, n))
    cx = C @ x0
    return QP(
        H,
        3.0 * rng.standard_normal(n),
        A,
        A @ x0,
        C,
        cx - rng.uniform(0, 0.2, m_in),
        cx + rng.uniform(0, 0.2, m_in),
        x0 - rng.uniform(0, 0.3, n),
        x0 + rng.uniform(0, 0.3, n),
    )


def perturbed(base: QP, rng: np.random.Generator) -> QP:
    return QP(
        base.H,
        base.g + 0.05 * rng.standard_normal(base.n),
        base.A_eq,
        base.b_eq,
        base.C,
        base.l,
        base.u,
        base.lb,
        base.ub,
    )


def median_us(samples: list[float]) -> float:
    return 1e6 * statistics.median(samples)


def run(sizes: list[int], reps: int, names: list[str]) -> list[dict]:
    rows = []
    for n in sizes:
        rng = np.random.default_rng(n)
        base = problem(rng, n)
        sequence = [perturbed(base, rng) for _ in range(reps)]
        reference = [get_backend("quadprog").solve(qp) for qp in sequence]
        for name in names:
            cold, warm, err = [], [], 0.0
            backend = get_backend(name)
            backend.solve(sequence[0], slot="warm")
            for qp, x_ref in zip(sequence, reference, strict=True):
                t0 = time.perf_counter()
                x = get_backend(name).solve(qp)
                cold.append(time.perf_counter() - t0)
                t0 = time.perf_counter()
                x_warm = backend.solve(qp, slot="warm")
                warm.append(time.perf_counter() - t0)
                err = max(
                    err, float(np.max(np.abs(x - x_ref))), float(np.max(np.abs(x_warm - x_ref)))
                )
            rows.append(
                {
                    "n": n,
                    "backend": name,
                    "cold_us": median_us(cold),
                    "warm_us": median_us(warm),
                    "max_err": err,
                    "exact": backend.exact,
                }
            )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reps", type=int, default=200)
    parser.add_argument("--sizes", type=int, nargs="*", default=[7, 20, 38])
    args = parser.parse_args()
    names = [s for s in available_solvers() if not s.startswith("qpsolvers:")]
    names += [s for s in available_solvers() if s == "qpsolvers:daqp"]
    warnings.simplefilter("ignore")
    rows = run(args.sizes, args.reps, names)
    print(f"{'n':>3} {'backend':<18} {'cold µs':>9} {'warm µs':>9} {'max |x − x_quadprog|':>22}")
    for r in rows:
        print(
            f"{r['n']:>3} {r['backend']:<18} {r['cold_us']:>9.1f} {r['warm_us']:>9.1f} "
            f"{r['max_err']:>22.2e}"
        )


if __name__ == "__main__":
    main()
