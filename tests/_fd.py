"""Finite differences along tangent directions, written apart from taskqp's own helpers."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin

import taskqp as tq


def tangent_central_difference(
    robot: tq.Robot, q: np.ndarray, f: Callable[[np.ndarray], np.ndarray], delta: float = 1e-6
) -> np.ndarray:
    """``(f(q ⊕ δ eᵢ) − f(q ⊖ δ eᵢ)) / 2δ`` as columns (``⊕`` = ``pin.integrate``)."""
    columns = []
    for i in range(robot.nv):
        step = np.zeros(robot.nv)
        step[i] = delta
        hi = np.atleast_1d(f(pin.integrate(robot.model, q, step)))
        lo = np.atleast_1d(f(pin.integrate(robot.model, q, -step)))
        columns.append((hi - lo) / (2 * delta))
    return np.stack(columns, axis=-1)


def random_configuration(robot: tq.Robot, rng: np.random.Generator, spread: float = 0.3):
    """``q0 ⊕ δ`` with a random tangent δ, joints kept inside their finite limits."""
    q = pin.integrate(robot.model, robot.q0, spread * rng.standard_normal(robot.nv))
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    finite = (lo > -1e10) & (hi < 1e10)
    lo, hi = lo[finite], hi[finite]
    margin = 0.02 * (hi - lo)
    q[finite] = np.clip(q[finite], lo + margin, hi - margin)
    return q
