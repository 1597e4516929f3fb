"""The compiled IK loop's own generator (taskqp.ik.seeds, SeededUniform in C++) against
NumPy's: the same seed gives the same numbers, the same restart starts, the same solve."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import taskqp as tq
from taskqp import ik
from taskqp.ik.seeds import SeedWords, numpy_seed, random_start, seed_words
from taskqp.kernel import step as step_kernel

pytestmark = pytest.mark.skipif(
    not step_kernel.available(), reason=f"no one-call step: {step_kernel.reason()}"
)

ENTROPIES = [0, 1, 5, 2**32 - 1, 2**32, 2**64 + 7, 2**127 + 12345, 10**38, [3, 2**33, 0]]
SPAWN_KEYS = [(), (0,), (3,), (7, 1), (2**33, 5, 0)]


def drawn(seed, n: int) -> np.ndarray:
    words = seed_words(seed)
    assert words is not None
    return step_kernel.module().seeded_random(words[0], words[1], n)


@pytest.mark.parametrize("entropy", ENTROPIES, ids=str)
def test_the_step_draws_numpys_numbers(entropy):
    for spawn_key in SPAWN_KEYS:
        expected = np.random.default_rng(np.random.SeedSequence(entropy, spawn_key=spawn_key))
        assert np.array_equal(drawn(SeedWords(entropy, spawn_key), 64), expected.random(64))
        sequence = np.random.SeedSequence(entropy, spawn_key=spawn_key)
        assert np.array_equal(drawn(sequence, 8), np.random.default_rng(sequence).random(8))


def test_int_seeds_and_fresh_entropy():
    for seed in range(300):
        assert np.array_equal(drawn(seed, 16), np.random.default_rng(seed).random(16))
    fresh = np.random.SeedSequence()  # 128 bits from the OS
    assert np.array_equal(drawn(fresh, 16), np.random.default_rng(fresh).random(16))


def test_seeds_the_step_cannot_read_go_to_numpy():
    assert seed_words(-1) is None
    assert seed_words(1.5) is None
    assert seed_words(None) is None
    assert seed_words(np.random.default_rng(0)) is None
    assert seed_words(np.random.SeedSequence(5, pool_size=8)) is None
    words = SeedWords(9, (1, 2))
    assert numpy_seed(words).spawn_key == (1, 2) and numpy_seed(words).entropy == 9
    assert numpy_seed(7) == 7


def test_random_starts_are_the_default_samplers(panda):
    for k in range(50):
        seed = SeedWords(2026 + k, (k, 0))
        expected = ik.sample_configuration(panda, np.random.default_rng(seed.sequence()))
        assert np.array_equal(random_start(panda, seed), expected)


@pytest.mark.parametrize("spread", [1.0, 0.4])
def test_restarts_drawn_in_cpp_give_numpys_solve(panda, spread):
    """A solve that restarts: the C++ draws (an int seed) and NumPy's (a Generator, drawn
    before the call) give the same restarts, iterates and result, bit for bit."""
    far = pin.SE3(np.eye(3), np.array([2.0, 0.0, 0.5]))  # out of reach: every restart used
    task = tq.FrameTask("panda_hand", far)
    options = {"max_iterations": 60, "max_restarts": 6, "restart_spread": spread}
    q0 = ik.sample_configuration(panda, np.random.default_rng(3))
    by_step = ik.solve(panda, [[task]], q0, seed=11, **options)
    by_numpy = ik.solve(panda, [[task]], q0, seed=np.random.default_rng(11), **options)
    assert by_step.loop == by_numpy.loop == "compiled"
    assert by_step.restarts == by_numpy.restarts >= 3
    assert np.array_equal(by_step.q, by_numpy.q)
    assert by_step.errors == by_numpy.errors and by_step.iterations == by_numpy.iterations
    python = ik.solve(panda, [[task]], q0, seed=11, loop="python", **options)
    assert python.restarts == by_step.restarts and python.iterations == by_step.iterations
    np.testing.assert_allclose(python.q, by_step.q, rtol=0.0, atol=1e-9)
