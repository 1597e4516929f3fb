"""Shared fixtures and the hypothesis profiles (bounded in CI, longer locally)."""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

import taskqp as tq

settings.register_profile(
    "ci", max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.register_profile(
    "dev", max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


@pytest.fixture(scope="session")
def planar() -> tq.Robot:
    return tq.Robot.planar(n_links=5, link_length=0.4)


@pytest.fixture(scope="session")
def panda() -> tq.Robot:
    return tq.Robot.from_example("panda")


@pytest.fixture(scope="session")
def talos() -> tq.Robot:
    return tq.Robot.from_example("talos")


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261213)
