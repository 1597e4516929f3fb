"""The formulations are given a plain, immutable spec, not the Solver."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import taskqp as tq
from taskqp.configuration import as_configuration
from taskqp.formulations.lexicographic import LexicographicQP
from taskqp.formulations.spec import FormulationSpec
from taskqp.formulations.weighted import WeightedQP


def _problem(rng: np.random.Generator, nv: int = 4) -> tuple[tq.Stack, list[tq.LinearTask]]:
    top = tq.LinearTask(rng.standard_normal((2, nv)), rng.standard_normal(2), name="top")
    rest = tq.LinearTask(np.eye(nv), rng.standard_normal(nv), cost=0.5, name="rest")
    return tq.Stack([[top], [rest]]), [top, rest]


def test_the_solver_builds_a_frozen_spec_of_its_arguments() -> None:
    stack, _ = _problem(np.random.default_rng(0))
    hard = tq.LinearTask(np.ones((1, 4)), np.zeros(1), name="hard")
    solver = tq.Solver(
        stack, solver="daqp", constraints=hard, eps=1e-6, damping=0.1, fast_path=False
    )
    spec = solver.spec
    assert spec.stack is solver.stack
    assert spec.constraints == (hard,) and spec.limits == ()
    assert (spec.eps, spec.damping, spec.solver_name) == (1e-6, 0.1, "daqp")
    assert dict(spec.options) == {"fast_path": False}
    with pytest.raises(dataclasses.FrozenInstanceError):
        spec.eps = 1.0  # type: ignore[misc]
    with pytest.raises(TypeError):
        spec.options["fast_path"] = True  # type: ignore[index]
    # The formulation holds the spec, and no Solver.
    assert solver._impl.spec is spec
    assert not any(v is solver for v in vars(solver._impl).values())


def test_a_spec_given_a_mutable_list_keeps_its_own_copy() -> None:
    stack, _ = _problem(np.random.default_rng(1))
    limits: list = []
    spec = FormulationSpec(stack, limits=limits, constraints=[])
    limits.append(object())
    assert spec.limits == ()


def test_formulations_built_from_a_spec_alone_solve_the_stack() -> None:
    rng = np.random.default_rng(2)
    nv = 4
    stack, (top, rest) = _problem(rng, nv)
    spec = FormulationSpec(stack, solver_name="daqp", damping=1e-3)
    q = np.zeros(nv)
    dt = 0.01
    # Weighted: (Σ AᵀWA + λI)⁻¹ Σ AᵀWb, written out here.
    A = np.vstack([top.A, 0.5 * rest.A])
    b = np.concatenate([top.b, 0.5 * rest.b])
    expected = np.linalg.solve(A.T @ A + 1e-3 * np.eye(nv), A.T @ b)
    v = WeightedQP(spec, fast_path=False).solve(as_configuration(q), dt)
    assert np.allclose(v, expected, atol=1e-8)
    # Lexicographic: the top rows hold exactly, the rest in the freedom left.
    v = LexicographicQP(dataclasses.replace(spec, damping=None)).solve(as_configuration(q), dt)
    assert np.allclose(top.A @ v, top.b, atol=1e-9)
    Z = np.linalg.svd(top.A)[2][2:].T  # the top level's null space
    w = np.linalg.lstsq(rest.A @ Z, rest.b - rest.A @ np.linalg.pinv(top.A) @ top.b, rcond=None)[0]
    assert np.allclose(v, np.linalg.pinv(top.A) @ top.b + Z @ w, atol=1e-8)


def test_the_fallback_reference_reads_the_spec_on_its_own_backend() -> None:
    spec = FormulationSpec(
        tq.Stack([[tq.LinearTask(np.eye(2), np.zeros(2))]]),
        solver_name=None,
        backend_options={"iter_limit": 5},
    )
    other = spec.on_backend("daqp")
    assert (other.solver_name, dict(other.backend_options)) == ("daqp", {})
    assert other.stack is spec.stack and spec.solver_name is None
