"""Starting the server: one process, or `workers` processes on one port (`workers.py`).

Each worker is a whole server (its own models, ground-task cache, planning threads and counters) built by
`worker_app.app_from_environment` from the settings left in the environment. Workers share nothing mutable.
"""

from __future__ import annotations

import dataclasses
import ipaddress
import os
import sys
from pathlib import Path

from ..pddl import TeriyakiError
from .config import Limits, ServerOptions
from .worker_app import CONFIG_ENV, settings_json


def is_loopback(host: str) -> bool:
    """Whether `host` is reachable from this machine only."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:  # a host name: it may resolve to anything
        return False


def check_exposure(host: str, options: ServerOptions, insecure: bool) -> None:
    """Refuse to serve beyond this machine without an API key, unless the user said --insecure."""
    if not is_loopback(host) and not options.api_keys and not insecure:
        raise TeriyakiError(f"--host {host}: listening beyond this machine needs an API key (--api-key KEY or "
                            "TERIYAKI_API_KEY), or --insecure to serve anyone who can reach the port")


def serve(models: dict[str, Path], limits: Limits, options: ServerOptions, host: str, port: int,
          workers: int = 1, preload: bool = True, log_level: str = "warning") -> None:
    """Run the server until it is stopped (SIGINT / SIGTERM)."""
    import uvicorn  # noqa: PLC0415 (the serve extra)

    if workers < 1:
        raise TeriyakiError(f"--workers {workers}: at least 1")
    per_worker = options
    if options.rate is not None:  # each worker keeps its own buckets: share the rate between them
        per_worker = dataclasses.replace(options, rate=options.rate / workers)
    os.environ[CONFIG_ENV] = settings_json(models, limits, per_worker, preload)
    print(f"teriyaki serve: http://{host}:{port} ({workers} worker{'s' if workers > 1 else ''}"
          f"{', API key required' if options.api_keys else ''})", file=sys.stderr, flush=True)
    if workers > 1:
        from .workers import supervise  # noqa: PLC0415

        supervise(workers, host, port, log_level)
        return
    uvicorn.run("teriyaki.serve.worker_app:app_from_environment", factory=True, host=host, port=port,
                log_level=log_level, timeout_graceful_shutdown=5)
