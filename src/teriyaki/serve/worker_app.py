"""One server process's app, built from settings in its environment: uvicorn, the `--workers` processes
and Ray Serve's replicas start fresh interpreters, so the settings travel as JSON, not as objects."""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path

from ..pddl import TeriyakiError
from .config import Limits, ServerOptions

CONFIG_ENV = "TERIYAKI_SERVE_CONFIG"


def settings_json(models: dict[str, Path], limits: Limits, options: ServerOptions, preload: bool) -> str:
    """What `app_from_environment` reads: the settings of one worker (or Ray replica) as JSON."""
    return json.dumps({"models": {k: str(v) for k, v in models.items()}, "limits": dataclasses.asdict(limits),
                       "options": dataclasses.asdict(options), "preload": preload})


def app_from_environment():
    """One worker's app, from the settings `serve` left in the environment (imported by uvicorn)."""
    from .app import create_app  # noqa: PLC0415
    from .registry import Registry  # noqa: PLC0415

    try:
        cfg = json.loads(os.environ[CONFIG_ENV])
    except (KeyError, json.JSONDecodeError):
        raise TeriyakiError(f"{CONFIG_ENV}: not set by `teriyaki serve` (start the server with that command)") from None
    registry = Registry(models={k: Path(v) for k, v in cfg["models"].items()}, limits=Limits(**cfg["limits"]))
    if cfg["preload"]:
        registry.preload()
    options = cfg["options"]
    options["api_keys"] = tuple(options["api_keys"])
    return create_app(registry, ServerOptions(**options))
