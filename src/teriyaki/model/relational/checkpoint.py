"""Relational checkpoints: safetensors weights + one JSON config (architecture, hyper-parameters and the
domain vocabulary: types, predicates, action schemas; never object names)."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

from safetensors import safe_open
from safetensors.torch import load_file, save_file

from ...atomic import atomic_write_json
from ...pddl import TeriyakiError
from ..arch import ARCH, checkpoint_arch  # noqa: F401 (checkpoint_arch re-exported)
from .graph import Vocabulary
from .network import RelationalConfig, RelationalNet

WEIGHTS, CONFIG = "model.safetensors", "config.json"


def save_relational(path: str | Path, net: RelationalNet, extra: dict | None = None) -> None:
    path = Path(path)
    path.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().contiguous().clone() for k, v in net.state_dict().items()}
    fd, tmp = tempfile.mkstemp(dir=path, suffix=".tmp")
    os.close(fd)
    save_file(state, tmp)
    os.replace(tmp, path / WEIGHTS)
    atomic_write_json(path / CONFIG, {"arch": ARCH, "relational": net.cfg.to_dict(), "vocab": net.vocab.to_dict(),
                                      **(extra or {})})


def save_dk(path: str | Path, net: RelationalNet, extra: dict | None = None) -> None:
    """The single-file form (the IPC learning track's domain knowledge file): weights, with the config in
    the safetensors metadata; written to a temporary file beside it, then renamed over it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().contiguous().clone() for k, v in net.state_dict().items()}
    config = {"arch": ARCH, "relational": net.cfg.to_dict(), "vocab": net.vocab.to_dict(), **(extra or {})}
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        save_file(state, tmp, metadata={"teriyaki": json.dumps(config, sort_keys=True)})
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def load_relational(path: str | Path) -> tuple[RelationalNet, dict]:
    """A model folder (model.safetensors + config.json) or a single-file DK (see `save_dk`)."""
    path = Path(path)
    if path.is_file():
        return _load_dk(path)
    for name in (WEIGHTS, CONFIG):
        if not (path / name).exists():
            raise TeriyakiError(f"{path}: not a teriyaki model (missing {name})")
    try:
        meta = json.loads((path / CONFIG).read_text())
        net = RelationalNet(Vocabulary.from_dict(meta["vocab"]), RelationalConfig(**meta["relational"]))
        net.load_state_dict(load_file(path / WEIGHTS))
    except Exception as e:  # noqa: BLE001 (safetensors' own error type included: any failure is a bad file)
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise TeriyakiError(f"{path}: not a loadable relational model ({first})") from None
    net.eval()
    return net, meta


def _load_dk(path: Path) -> tuple[RelationalNet, dict]:
    try:
        with safe_open(str(path), framework="pt") as f:
            meta = json.loads((f.metadata() or {})["teriyaki"])
        net = RelationalNet(Vocabulary.from_dict(meta["vocab"]), RelationalConfig(**meta["relational"]))
        net.load_state_dict(load_file(path))
    except Exception as e:  # noqa: BLE001 (safetensors' own error type included: any failure is a bad file)
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise TeriyakiError(f"{path}: not a teriyaki domain knowledge file ({first})") from None
    net.eval()
    return net, meta
