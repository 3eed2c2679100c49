"""The server as a Ray Serve deployment: replicas on every machine of a Ray cluster, scaled by load.

Each replica is the same app as one worker (`worker_app.app_from_environment`, built on the replica from
the settings in its environment), so streaming, cancel, limits and keys behave the same; Ray's proxy on each
node takes the HTTP connections and sends each request to a replica with room (`max_ongoing_requests`),
and Serve's autoscaler adds replicas when the ongoing requests per replica pass `target_ongoing_requests`.

    ray start --head --port 6379                          # host A
    ray start --address A:6379                            # host B (and more), teriyaki installed on each
    teriyaki serve --ray --ray-address A:6379 --host 0.0.0.0 --api-key KEY --replicas 1:4
"""

from __future__ import annotations

import logging
import signal
import sys
import threading
from pathlib import Path

from ..pddl import TeriyakiError
from .config import Limits, ServerOptions
from .worker_app import CONFIG_ENV, settings_json

DEPLOYMENT = "teriyaki"


def application(config: str, min_replicas: int, max_replicas: int):
    """The Serve application of the server with `config` (the JSON `worker_app.settings_json` writes)."""
    from ray import serve  # noqa: PLC0415 (the ray extra)

    from .worker_app import app_from_environment  # noqa: PLC0415

    deployment = serve.deployment(
        serve.ingress(app_from_environment)(), name=DEPLOYMENT,
        ray_actor_options={"num_cpus": 1, "runtime_env": {"env_vars": {CONFIG_ENV: config}}},
        autoscaling_config={"min_replicas": min_replicas, "max_replicas": max_replicas,
                            "target_ongoing_requests": 8, "upscale_delay_s": 5, "downscale_delay_s": 60},
        max_ongoing_requests=64, health_check_period_s=10)
    return deployment.bind()


def serve_on_ray(models: dict[str, Path], limits: Limits, options: ServerOptions, host: str, port: int,
                 address: str | None, replicas: tuple[int, int], preload: bool = True) -> None:
    """Deploy on the Ray cluster at `address` (None: a local one started here) and serve until stopped."""
    try:
        import ray  # noqa: PLC0415
        from ray import serve  # noqa: PLC0415
    except ImportError as e:
        raise TeriyakiError(f"serve --ray needs Ray Serve: pip install 'ray[serve]' ({e.name} missing)") from None
    low, high = replicas
    if not 1 <= low <= high:
        raise TeriyakiError(f"--replicas {low}:{high}: expected 1 <= MIN <= MAX")
    config = settings_json(models, limits, options, preload)  # a rate limit applies per replica
    quiet = dict(logging_level=logging.WARNING, log_to_driver=False, include_dashboard=False)
    try:  # no address: a private local instance, even where `ray start` left a cluster running
        ray.init(address=address or "local", **quiet)
    except (ConnectionError, ValueError, RuntimeError) as e:
        raise TeriyakiError(f"--ray-address {address}: cannot connect to a Ray cluster ({e})" if address else
                            f"serve --ray: cannot start a local Ray instance ({e})") from None
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    try:
        serve.start(http_options={"host": host, "port": port})
        serve.run(application(config, low, high), name=DEPLOYMENT, route_prefix="/")
        print(f"teriyaki serve: http://{host}:{port} on Ray ({ray.cluster_resources().get('CPU', 0):g} CPUs, "
              f"{low}-{high} replicas)", file=sys.stderr, flush=True)
        stop.wait()
    finally:
        serve.shutdown()
        ray.shutdown()


def replicas_arg(text: str) -> tuple[int, int]:
    """`N` or `MIN:MAX`."""
    low, _, high = text.partition(":")
    try:
        return int(low), int(high or low)
    except ValueError:
        raise TeriyakiError(f"--replicas {text}: expected N or MIN:MAX") from None

