"""Connecting to Ray: a local cluster on this machine, or a running one by address."""

from __future__ import annotations

import logging
import os
from contextlib import contextmanager

from pc_drake.errors import ConfigurationError, first_line

__all__ = ["RayUnavailable", "import_ray", "connect", "cluster_cpus", "ENV_VARS"]

INSTALL_HINT = "pip install -e \".[ray]\" (the project's 'ray' extra)"
ENV_VARS = ("PC_DRAKE_CACHE", "PC_DRAKE_HOME")
"""Passed on to the workers of a local cluster, so that they read and write the driver's folders."""


class RayUnavailable(ConfigurationError):
    """Ray is not installed, or the cluster cannot be reached."""


def import_ray():
    """The ``ray`` module, or a one-line ``RayUnavailable`` that says which extra to install."""
    try:
        import ray
    except ImportError:
        raise RayUnavailable(f"--ray needs Ray, which is not installed here: {INSTALL_HINT}") from None
    return ray


@contextmanager
def connect(address: str, *, num_cpus: int | None = None):
    """Ray, initialised for the duration of the ``with`` block, then shut down.

    Args:
        address: ``local`` (start a cluster of this machine's cores for this command), ``auto``
            (the cluster that ``ray start`` runs on this machine) or a head node's
            ``HOST:PORT`` / ``ray://HOST:PORT``.
        num_cpus: cores of a ``local`` cluster (default: all of this machine's).
    """
    ray = import_ray()
    if not isinstance(address, str) or not address.strip():
        raise RayUnavailable("--ray expects local, auto or a head node's HOST:PORT")
    if address not in ("local", "auto"):
        _probe(address)  # Ray itself retries an unreachable head for minutes
    options = {"include_dashboard": False, "log_to_driver": False, "logging_level": logging.WARNING}
    try:
        if address == "local":
            env = {k: os.environ[k] for k in ENV_VARS if k in os.environ}
            ray.init(address="local", num_cpus=num_cpus or os.cpu_count() or 1, runtime_env={"env_vars": env} if env else None,
                     **options)
        else:
            ray.init(address=address, **options)
    except (ConnectionError, RuntimeError, ValueError, TimeoutError) as exc:
        raise RayUnavailable(f"cannot reach the Ray cluster at {address!r}: {first_line(exc, 160)}") from None
    try:
        yield ray
    finally:
        ray.shutdown()


def _probe(address: str, timeout: float = 5.0) -> None:
    """A one-line ``RayUnavailable`` unless a TCP connection to ``[ray://]HOST:PORT`` opens."""
    import socket

    host, sep, port = address.removeprefix("ray://").rpartition(":")
    if not sep or not host or not port.isdigit():
        raise RayUnavailable(f"--ray expects local, auto or a head node's HOST:PORT, got {address!r}")
    try:
        socket.create_connection((host, int(port)), timeout=timeout).close()
    except OSError as exc:
        raise RayUnavailable(f"cannot reach the Ray cluster at {address!r}: {first_line(exc, 120)}") from None


def cluster_cpus(ray) -> int:
    """The cluster's CPUs (all nodes)."""
    return max(1, int(ray.cluster_resources().get("CPU", 1)))
