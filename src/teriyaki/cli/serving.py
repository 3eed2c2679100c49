"""`teriyaki serve`: the HTTP planning server (FastAPI + uvicorn, the serve extra)."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from ..pddl.errors import TeriyakiError
from ..serve.config import Limits, ServerOptions
from .options import default_of, given

LIMIT_OPTIONS = ("max_request_bytes", "max_objects", "max_steps", "time_limit", "body_timeout")
LIMIT_RENAME = {"max_request_bytes": "request_bytes", "max_objects": "objects", "max_steps": "plan_steps",
                "time_limit": "seconds", "body_timeout": "body_seconds"}


def add_serve(sub: argparse._SubParsersAction) -> None:
    sv = sub.add_parser("serve", help="an HTTP planning server: streaming /v1/plan, OpenAI-style /v1/completions")
    sv.add_argument("--host", default="127.0.0.1", help="interface (default 127.0.0.1: this machine only; any other "
                    "needs an API key or --insecure)")
    sv.add_argument("--port", type=int, default=8000)
    sv.add_argument("--api-key", action="append", default=[], metavar="KEY",
                    help="accept this key (Authorization: Bearer KEY or X-API-Key; repeatable, each key its own "
                    "rate limit); default: TERIYAKI_API_KEY (comma-separated), else none")
    sv.add_argument("--insecure", action="store_true", help="allow a non-loopback --host without an API key")
    sv.add_argument("--model", action="append", default=[], metavar="NAME=DIR",
                    help="serve a trained model under NAME (repeatable); the shipped models are always served")
    sv.add_argument("--workers", type=int, default=1, help="server processes sharing the port (default 1)")
    sv.add_argument("--threads", type=int, help=f"planning threads per worker (default "
                    f"{default_of(ServerOptions, 'threads')})")
    sv.add_argument("--rate-limit", type=float, metavar="R", help="requests per second per API key (per client "
                    "address without keys), shared by the workers; over it: 429 (default: unlimited)")
    sv.add_argument("--rate-burst", type=int, metavar="B", help=f"requests a key may make at once before the rate "
                    f"applies (default {default_of(ServerOptions, 'burst')})")
    sv.add_argument("--ray", action="store_true", help="serve as a Ray Serve deployment (replicas across a Ray "
                    "cluster, scaled by load; needs ray[serve])")
    sv.add_argument("--ray-address", metavar="HOST:PORT", help="the Ray cluster to join (default: start a local one)")
    sv.add_argument("--replicas", default="1:2", metavar="MIN:MAX", help="with --ray: replicas, autoscaled between "
                    "MIN and MAX (default 1:2)")
    sv.add_argument("--no-preload", action="store_true", help="load models at their first request")
    sv.add_argument("--log-level", default="warning", choices=["critical", "error", "warning", "info", "debug"])
    g = sv.add_argument_group("limits per request")
    for dest, what in (("max_request_bytes", "request body bytes"), ("max_objects", "objects per problem"),
                       ("max_steps", "the largest max_steps a request may ask for"), ("time_limit", "seconds"),
                       ("body_timeout", "seconds a client may take to send its body (then 408)")):
        kind = float if dest in ("time_limit", "body_timeout") else int
        g.add_argument("--" + dest.replace("_", "-"), type=kind,
                       help=f"{what} (default {default_of(Limits, LIMIT_RENAME[dest])})")
    sv.set_defaults(func=run_serve)


def run_serve(args: argparse.Namespace) -> int:
    try:
        import uvicorn  # noqa: F401, PLC0415 (optional: the serve extra)

        from ..serve import launch  # noqa: PLC0415
    except ImportError as e:
        raise TeriyakiError(f"serve needs the serve extra: pip install -e '.[serve]' ({e.name} missing)") from None
    models = {}
    for item in args.model:
        name, sep, path = item.partition("=")
        if not sep or not Path(path, "model.safetensors").exists():
            raise TeriyakiError(f"--model {item}: expected NAME=DIR with DIR/model.safetensors")
        models[name] = Path(path)
    keys = tuple(args.api_key) or tuple(k for k in os.environ.get("TERIYAKI_API_KEY", "").split(",") if k)
    if args.rate_limit is not None and args.rate_limit <= 0:
        raise TeriyakiError(f"--rate-limit {args.rate_limit:g}: requests per second must be positive")
    options = ServerOptions(api_keys=keys, rate=args.rate_limit,
                            **given(args, ServerOptions, ("threads", "rate_burst"), {"rate_burst": "burst"}))
    if options.threads < 1 or options.burst < 1:
        raise TeriyakiError("--threads and --rate-burst: at least 1")
    launch.check_exposure(args.host, options, args.insecure)
    limits = Limits(**given(args, Limits, LIMIT_OPTIONS, LIMIT_RENAME))
    if args.ray:
        from ..serve import ray_serve  # noqa: PLC0415 (the ray extra)

        ray_serve.serve_on_ray(models, limits, options, args.host, args.port, args.ray_address,
                               ray_serve.replicas_arg(args.replicas), not args.no_preload)
    elif args.ray_address:
        raise TeriyakiError("--ray-address needs --ray")
    else:
        launch.serve(models, limits, options, args.host, args.port, args.workers, not args.no_preload,
                     args.log_level)
    return 0


COMMANDS = (add_serve,)
