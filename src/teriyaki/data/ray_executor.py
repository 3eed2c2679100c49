"""`dataset build --executor ray`: solve problems as Ray tasks on a local instance or an existing cluster.

Problems travel in chunks as text and plans come back as text (see `worker.py`), so the nodes need
teriyaki installed but no shared file system. A worker that dies (killed, out of memory, node lost) is
retried by Ray (`max_retries`): its chunk runs again from scratch and, since only the driver writes
files and journals records, nothing is lost or recorded twice. If the retries run out the build stops
with an error; the journal keeps every finished record and a rerun solves only the rest.

To use a running cluster: `ray start --head --port 6379` on the head node (`ray start --address
HEAD:6379` on the others), then `teriyaki dataset build ... --executor ray --ray-address HEAD:6379`
(or set RAY_ADDRESS). Without an address a private local instance with `--workers` CPUs is started
and shut down at the end.
"""

from __future__ import annotations

import logging
import os
import socket
from collections.abc import Callable

from ..pddl import TeriyakiError
from .worker import WorkerArgs, ensure_worker, solve_one

CHUNK = 4  # problems per task: small, so a killed worker costs little work
MAX_RETRIES = 5  # Ray reruns a task whose worker process died this many times


def _check_reachable(address: str) -> None:
    """Fail in seconds, not after Ray's minutes of retries, when nothing listens at HOST:PORT."""
    host, _, port = address.rpartition(":")
    if not host or not port.isdigit() or "://" in address:
        return  # "auto", "ray://...": left to Ray
    try:
        socket.create_connection((host, int(port)), timeout=5).close()
    except OSError as e:
        raise TeriyakiError(f"--ray-address {address}: cannot connect to a Ray cluster ({e.strerror or e})") from None


def _solve_chunk(args: WorkerArgs, items: list[tuple[str, str]]) -> list[dict]:
    ensure_worker(args)
    return [solve_one(item) for item in items]


def solve_on_ray(items: list[tuple[str, str]], args: WorkerArgs, record: Callable[[dict], None], workers: int,
                 address: str | None = None, chunk: int = CHUNK) -> None:
    """Solve `items` (id, problem text) as Ray tasks; `record` is called once per finished problem."""
    try:
        import ray  # noqa: PLC0415 (optional dependency)
    except ImportError:
        raise TeriyakiError("--executor ray needs Ray: pip install -e '.[ray]'") from None
    address = address or os.environ.get("RAY_ADDRESS")
    started_here = not ray.is_initialized()
    if started_here:
        options = dict(logging_level=logging.WARNING, log_to_driver=False, include_dashboard=False)
        if address:
            _check_reachable(address)
        try:
            if address:
                ray.init(address=address, **options)
            else:  # "local": a private instance even where `ray start` left a cluster running
                ray.init(address="local", num_cpus=workers, **options)
        except (ConnectionError, ValueError, RuntimeError) as e:
            if not address:
                raise TeriyakiError(f"--executor ray: cannot start a local Ray instance ({e})") from None
            hint = "" if os.environ.get("RAY_AUTH_MODE") else "; a cluster with token authentication needs " \
                "RAY_AUTH_MODE=token and RAY_AUTH_TOKEN here too"
            raise TeriyakiError(f"--ray-address {address}: cannot connect to a Ray cluster ({e}){hint}") from None
    try:
        remote = ray.remote(num_cpus=1, max_retries=MAX_RETRIES)(_solve_chunk)
        args_ref = ray.put(args)
        chunks = [items[i:i + chunk] for i in range(0, len(items), chunk)]
        window = max(2, 2 * int(ray.cluster_resources().get("CPU", workers)))  # bounded object-store use
        in_flight: list = []
        while chunks or in_flight:
            while chunks and len(in_flight) < window:
                in_flight.append(remote.remote(args_ref, chunks.pop(0)))
            ready, in_flight = ray.wait(in_flight, num_returns=1)
            try:
                records = ray.get(ready[0])
            except ray.exceptions.RayError as e:
                first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
                raise TeriyakiError(f"Ray task failed after {MAX_RETRIES} retries ({first}); the journal keeps "
                                    "the finished problems: rerun to resume") from None
            for rec in records:
                record(rec)
    finally:
        if started_here:
            ray.shutdown()
