"""``engine="ray"``: the batch's chunks as Ray tasks, on this machine or on a cluster.

Ray is optional (``pip install "taskqp[distributed]"``). With no address a Ray instance
is started here with ``workers`` CPUs; with an address (``ray://head:10001`` for Ray
Client, ``head:6379`` or ``auto`` for a node of the cluster) the same call runs on the
cluster, whose nodes need taskqp installed. The address is probed first, so a cluster
that does not answer gives a :class:`~taskqp.exceptions.ClusterError` within
``CONNECT_TIMEOUT`` seconds instead of a hang.
"""

from __future__ import annotations

import hashlib
import pickle
import socket
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from ..exceptions import ClusterError, UnsupportedError

#: Seconds to wait for a cluster's address to accept a connection.
CONNECT_TIMEOUT = 5.0

# Each Ray worker process unpickles a problem once, however many chunks it solves.
_PROBLEMS: dict[str, Any] = {}


def _ray() -> Any:
    try:
        import ray
    except ImportError as exc:
        raise UnsupportedError(
            "engine='ray' needs Ray: pip install 'taskqp[distributed]' (or pip install ray)"
        ) from exc
    return ray


def host_port(address: str) -> tuple[str, int] | None:
    """``(host, port)`` of ``ray://host:port`` or ``host:port``; None for ``auto``/``local``."""
    if address in ("auto", "local"):
        return None
    rest = address.split("://", 1)[1] if "://" in address else address
    host, sep, port = rest.rpartition(":")
    if not sep or not host or not port.isdigit():
        raise ClusterError(
            f"Ray address {address!r} is not of the form ray://HOST:PORT, HOST:PORT or 'auto'",
            address,
        )
    return host.strip("[]"), int(port)


def probe(address: str, timeout: float = CONNECT_TIMEOUT) -> None:
    """Raise :class:`ClusterError` unless ``address`` accepts a TCP connection in ``timeout`` s."""
    hp = host_port(address)
    if hp is None:
        return
    try:
        with socket.create_connection(hp, timeout=timeout):
            pass
    except OSError as exc:
        raise ClusterError(
            f"no Ray cluster answers at {address!r} ({exc.strerror or exc}); start one with "
            "`ray start --head` on the head node, or check the address and port",
            address,
        ) from exc


def connect(address: str | None, workers: int) -> Any:
    """The ``ray`` module, initialised: reused if already so, else started or joined."""
    ray = _ray()
    if address not in (None, "local"):
        probe(address)  # also when Ray is up: an address that does not answer is a mistake
    if ray.is_initialized():
        return ray
    try:
        if address in (None, "local"):
            ray.init(
                num_cpus=workers, include_dashboard=False, log_to_driver=False,
                configure_logging=False,
            )  # fmt: skip
        else:
            ray.init(address=address, log_to_driver=False, configure_logging=False)
    except ClusterError:
        raise
    except (ConnectionError, RuntimeError, ValueError) as exc:
        where = "on this machine" if address in (None, "local") else f"at {address!r}"
        raise ClusterError(f"could not start or join Ray {where}: {exc}", address) from exc
    return ray


def _solve_chunk(payload: bytes, units: Sequence[Any]) -> list[tuple[int, list[Any]]]:
    from .units import solve_units

    key = hashlib.blake2b(payload, digest_size=16).hexdigest()
    problem = _PROBLEMS.get(key)
    if problem is None:
        _PROBLEMS.clear()  # one problem at a time: a long-lived worker does not pile them up
        problem = _PROBLEMS[key] = pickle.loads(payload)
    return solve_units(problem, units)


def run_ray(
    payload: bytes,
    chunks: list[list[Any]],
    workers: int,
    address: str | None,
    done: Callable[[int], None],
) -> Iterator[tuple[int, list[Any]]]:
    """Solve ``chunks`` as Ray tasks; yields ``(unit index, results)`` as they finish."""
    ray = connect(address, workers)
    remote = ray.remote(num_cpus=1)(_solve_chunk)
    problem_ref = ray.put(payload)
    pending = [remote.remote(problem_ref, chunk) for chunk in chunks]
    while pending:
        ready, pending = ray.wait(pending, num_returns=1)
        for entry in ray.get(ready[0]):
            done(len(entry[1]))
            yield entry
