"""Which family a model folder or file holds, and the checks both sequence-model loaders (torch and numpy)
share; nothing here imports torch (the CLI's cold start)."""

from __future__ import annotations

import json
from pathlib import Path

from ..pddl import TeriyakiError

ARCH = "relational"
CONFIG = "config.json"
SEQUENCE_FILES = ("model.safetensors", CONFIG, "vocab.json")


def require_files(path: Path, names: tuple[str, ...] = SEQUENCE_FILES) -> None:
    for name in names:
        if not (path / name).exists():
            raise TeriyakiError(f"{path}: not a teriyaki model (missing {name})")


def unloadable(path: Path, e: BaseException) -> TeriyakiError:
    """The one-line error for a model whose files exist but do not load (any reason: a bad file)."""
    first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
    return TeriyakiError(f"{path}: not a loadable teriyaki model ({first})")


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


def checkpoint_setting(path: str | Path) -> str:
    """'open-loop' (the paper's: the model writes the whole plan from the problem) or 'state-fed'."""
    config = Path(path) / CONFIG
    try:
        return str(json.loads(config.read_text()).get("setting", "state-fed"))
    except (OSError, json.JSONDecodeError, AttributeError):
        return "state-fed"
