"""engine="ray" (extra: distributed): Ray started on this machine gives the process pool's results.

Skipped when Ray is not installed, unless TASKQP_REQUIRE_RAY=1 (CI sets it, so a missing
extra fails there instead of skipping). Kept small: Ray takes seconds to start.
"""

from __future__ import annotations

import os
import socket
import time

import numpy as np
import pinocchio as pin
import pytest

import taskqp as tq
from taskqp import ik
from taskqp.exceptions import ClusterError

if os.environ.get("TASKQP_REQUIRE_RAY") != "1":
    pytest.importorskip("ray")


@pytest.fixture(scope="module")
def ray_here():
    import ray

    yield ray
    if ray.is_initialized():
        ray.shutdown()


def test_ray_on_this_machine_equals_process_pool(panda, ray_here):
    rng = np.random.default_rng(4)
    data = panda.model.createData()
    fid = panda.model.getFrameId("panda_hand")
    targets = []
    for _ in range(6):
        pin.framesForwardKinematics(panda.model, data, ik.sample_configuration(panda, rng))
        targets.append(data.oMf[fid].copy())
    stack = [[tq.FrameTask("panda_hand")]]
    pool = ik.solve_batch(panda, stack, targets, q_init="random", seed=5, workers=2)
    on_ray = ik.solve_batch(
        panda, stack, targets, q_init="random", seed=5, workers=2, engine="ray", chunk_size=2
    )
    assert on_ray.engine == "ray"
    assert np.array_equal(pool.q, on_ray.q)
    assert np.array_equal(pool.iterations, on_ray.iterations)
    assert [r.reason for r in pool] == [r.reason for r in on_ray]


def test_reach_cli_on_ray_writes_the_process_pools_map(tmp_path, ray_here):
    from taskqp.cli import main

    common = ["reach", "planar:2", "--frame", "end_effector", "--grid", "x=-1.1:1.1:4",
              "y=-1.1:1.1:4", "--iterations", "30", "--plot", str(tmp_path / "m.png")]  # fmt: skip
    assert main([*common, "--out", str(tmp_path / "pool.npz"), "--workers", "2"]) == 0
    assert main([*common, "--out", str(tmp_path / "ray.npz"), "--ray", "local"]) == 0
    pool, on_ray = np.load(tmp_path / "pool.npz"), np.load(tmp_path / "ray.npz")
    assert np.array_equal(pool["q"], on_ray["q"])
    assert np.array_equal(pool["success"], on_ray["success"])


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_unanswering_address_is_a_clear_error_not_a_hang(panda):
    address = f"ray://127.0.0.1:{_closed_port()}"
    target = pin.SE3.Identity()
    t0 = time.monotonic()
    with pytest.raises(ClusterError, match=r"127\.0\.0\.1") as info:
        ik.solve_batch(panda, [[tq.FrameTask("panda_hand")]], [target], engine="ray",
                       address=address)  # fmt: skip
    assert info.value.address == address
    assert time.monotonic() - t0 < 30.0  # bounded by the probe's timeout, not Ray's retries


def test_malformed_address_is_named():
    with pytest.raises(ClusterError, match="not of the form"):
        ik.ray_engine.host_port("head-node")
