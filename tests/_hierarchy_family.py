"""Mixed strict hierarchies that are feasible by construction, for the level-optimality tests.

One problem of the family is a plain joint vector of ``nv`` (10 to 40) entries
and 2 to 6 levels, each of one kind:

- ``"eq"``: one LinearTask of full row rank (1 to 8 rows);
- ``"eq_rank2"``: one LinearTask of 3 to 6 rows and rank 2 whose targets are not
  in the range of its rows (the level cannot reach zero residual, alone);
- ``"eq2"``: two LinearTasks with different per-row costs in one level;
- ``"ineq"``: one LinearInequalityTask (2 to 5 rows), some rows one-sided, with
  sides away from ``A v = 0`` so that it binds.

On top: sometimes hard equalities (rows with ``b = 0``), sometimes hard
inequalities (around 0), and a velocity box tight enough that it binds. ``v = 0``
keeps every hard row and the box, so every problem is feasible: a backend that
reports a conflict is wrong.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import taskqp as tq

KINDS = ("eq", "eq_rank2", "eq2", "ineq")


@dataclass
class MixedProblem:
    """A stack on a plain joint vector with its box (as limits) and hard constraints."""

    seed: int
    kinds: tuple[str, ...]
    stack: tq.Stack
    limits: list
    constraints: list
    q: np.ndarray

    def describe(self) -> str:
        sizes = []
        for level in self.stack:
            sizes.append("+".join(str(_rows(t)) for t in level.tasks))
        hard = ",".join(t.name for t in self.constraints) or "none"
        levels = list(zip(self.kinds, sizes, strict=True))
        return f"seed {self.seed}, nv {self.q.size}, levels {levels}, hard {hard}"


def _rows(task) -> int:
    return task.A.shape[0]


def mixed_problem(seed: int, row_norm_costs: bool = False) -> MixedProblem:
    """The family member drawn by ``seed`` (numpy's generator: the same problem everywhere).

    ``row_norm_costs``: each inequality row gets the cost ``k/‖aᵢ‖`` (one ``k`` per
    level) instead of a random one: the weighting DAQP's hierarchical mode can
    reproduce. The rest of the problem is the same draw.
    """
    rng = np.random.default_rng(seed)
    nv = int(rng.integers(10, 41))
    n_levels = int(rng.integers(2, 7))
    kinds = tuple(str(k) for k in rng.choice(KINDS, n_levels))

    def equality(name: str, m: int, rank: int | None = None) -> tq.LinearTask:
        if rank is None:
            A = rng.standard_normal((m, nv))
        else:
            A = rng.standard_normal((m, rank)) @ rng.standard_normal((rank, nv))
        # Targets of a few rad/s: the box (below) stops most of them.
        b = 2.0 * rng.standard_normal(m)
        return tq.LinearTask(A, b, cost=rng.uniform(0.3, 3.0, m), name=name)

    def inequality(name: str) -> tq.LinearInequalityTask:
        m = int(rng.integers(2, 6))
        A = rng.standard_normal((m, nv))
        # Intervals away from 0 (either side): v = 0 breaks them, the level has work to do.
        centre = rng.choice([-1.0, 1.0], m) * rng.uniform(0.5, 3.0, m)
        half = rng.uniform(0.05, 0.5, m)
        lo, hi = centre - half, centre + half
        side = rng.integers(0, 3, m)  # 0: lower only, 1: upper only, 2: both
        lo[side == 1] = -np.inf
        hi[side == 0] = np.inf
        cost = rng.uniform(0.5, 2.0, m)
        if row_norm_costs:
            cost = cost[0] * np.sqrt(nv) / np.linalg.norm(A, axis=1)
        return tq.LinearInequalityTask(A, lo, hi, cost=cost, name=name)

    levels = []
    for k, kind in enumerate(kinds):
        if kind == "eq":
            levels.append([equality(f"eq{k}", int(rng.integers(1, 9)))])
        elif kind == "eq_rank2":
            levels.append([equality(f"rank2_{k}", int(rng.integers(3, 7)), rank=2)])
        elif kind == "eq2":
            levels.append(
                [
                    equality(f"eq{k}a", int(rng.integers(1, 5))),
                    equality(f"eq{k}b", int(rng.integers(1, 5))),
                ]
            )
        else:
            levels.append([inequality(f"ineq{k}")])
    constraints = []
    if rng.random() < 0.5:
        m = int(rng.integers(1, 4))
        constraints.append(tq.LinearTask(rng.standard_normal((m, nv)), np.zeros(m), name="hard_eq"))
    if rng.random() < 0.5:
        m = int(rng.integers(1, 4))
        lo = -rng.uniform(0.0, 0.3, m)
        hi = rng.uniform(0.0, 0.3, m)
        lo[rng.random(m) < 0.4] = -np.inf
        constraints.append(
            tq.LinearInequalityTask(rng.standard_normal((m, nv)), lo, hi, name="hard_ineq")
        )
    # A binding velocity box around 0 (q far from its position limits).
    v_max = rng.uniform(0.1, 1.0, nv)
    limits = [tq.VelocityLimit(v_max=v_max)]
    q = np.zeros(nv)
    return MixedProblem(seed, kinds, tq.Stack(levels), limits, constraints, q)
