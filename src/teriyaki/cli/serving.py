"""`teriyaki serve`: the HTTP planning server (FastAPI + uvicorn, the serve extra)."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from ..pddl.errors import TeriyakiError
from ..serve.config import Limits
from .options import default_of, given

LIMIT_OPTIONS = ("max_request_bytes", "max_objects", "max_steps", "time_limit")
LIMIT_RENAME = {"max_request_bytes": "request_bytes", "max_objects": "objects", "max_steps": "plan_steps",
                "time_limit": "seconds"}


def add_serve(sub: argparse._SubParsersAction) -> None:
    sv = sub.add_parser("serve", help="an HTTP planning server: streaming /v1/plan, OpenAI-style /v1/completions")
    sv.add_argument("--host", default="127.0.0.1", help="interface (default 127.0.0.1: this machine only)")
    sv.add_argument("--port", type=int, default=8000)
    sv.add_argument("--api-key", help="require this key (Authorization: Bearer KEY or X-API-Key); "
                    "default: TERIYAKI_API_KEY, else none")
    sv.add_argument("--model", action="append", default=[], metavar="NAME=DIR",
                    help="serve a trained model under NAME (repeatable); the shipped models are always served")
    sv.add_argument("--no-preload", action="store_true", help="load models at their first request")
    sv.add_argument("--log-level", default="warning", choices=["critical", "error", "warning", "info", "debug"])
    g = sv.add_argument_group("limits per request")
    for dest, what in (("max_request_bytes", "request body bytes"), ("max_objects", "objects per problem"),
                       ("max_steps", "the largest max_steps a request may ask for"), ("time_limit", "seconds")):
        kind = float if dest == "time_limit" else int
        g.add_argument("--" + dest.replace("_", "-"), type=kind,
                       help=f"{what} (default {default_of(Limits, LIMIT_RENAME[dest])})")
    sv.set_defaults(func=run_serve)


def run_serve(args: argparse.Namespace) -> int:
    try:
        import uvicorn  # noqa: PLC0415 (optional: the serve extra)

        from ..serve.app import create_app  # noqa: PLC0415
        from ..serve.registry import Registry  # noqa: PLC0415
    except ImportError as e:
        raise TeriyakiError(f"serve needs the serve extra: pip install -e '.[serve]' ({e.name} missing)") from None
    models = {}
    for item in args.model:
        name, sep, path = item.partition("=")
        if not sep or not Path(path, "model.safetensors").exists():
            raise TeriyakiError(f"--model {item}: expected NAME=DIR with DIR/model.safetensors")
        models[name] = Path(path)
    registry = Registry(models=models, limits=Limits(**given(args, Limits, LIMIT_OPTIONS, LIMIT_RENAME)))
    if not args.no_preload:
        registry.preload()
    key = args.api_key or os.environ.get("TERIYAKI_API_KEY") or None
    if args.host not in ("127.0.0.1", "localhost", "::1") and key is None:
        print(f"teriyaki serve: warning: listening on {args.host} without an API key", file=sys.stderr)
    print(f"teriyaki serve: http://{args.host}:{args.port} ({len(registry.listed())} models"
          f"{', API key required' if key else ''})", file=sys.stderr, flush=True)
    uvicorn.run(create_app(registry, key), host=args.host, port=args.port, log_level=args.log_level,
                timeout_graceful_shutdown=5)
    return 0


COMMANDS = (add_serve,)
