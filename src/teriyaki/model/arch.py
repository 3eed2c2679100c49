"""Which family a model folder or file holds, read without importing torch (the CLI's cold start)."""

from __future__ import annotations

import json
from pathlib import Path

from ..pddl import TeriyakiError

ARCH = "relational"
CONFIG = "config.json"


def checkpoint_arch(path: str | Path) -> str:
    """'relational' or 'sequence' (the GPT checkpoints, which predate the field), from config.json; a
    single file is a relational DK."""
    if Path(path).is_file():
        return ARCH
    config = Path(path) / CONFIG
    if not config.exists():
        raise TeriyakiError(f"{path}: not a teriyaki model (missing {CONFIG})")
    try:
        meta = json.loads(config.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise TeriyakiError(f"{config}: not a valid model config ({e})") from None
    if not isinstance(meta, dict):
        raise TeriyakiError(f"{config}: not a valid model config (expected a JSON object)")
    return str(meta.get("arch", "sequence"))
