"""Checkpoints: safetensors weights + JSON config + tokenizer vocabulary, loadable without the data."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import torch
from safetensors.torch import load_file, save_file

from ...atomic import atomic_write_json
from ..arch import require_files, unloadable
from .gpt import GPT, GPTConfig
from .tokenizer import Tokenizer

WEIGHTS, CONFIG, VOCAB = "model.safetensors", "config.json", "vocab.json"


def save_checkpoint(path: str | Path, model: GPT, tok: Tokenizer, extra: dict | None = None) -> None:
    path = Path(path)
    path.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().contiguous().clone() for k, v in model.state_dict().items() if k != "head.weight"}
    fd, tmp = tempfile.mkstemp(dir=path, suffix=".tmp")
    os.close(fd)
    save_file(state, tmp)
    os.replace(tmp, path / WEIGHTS)
    tok.save(path / VOCAB)
    atomic_write_json(path / CONFIG, {"gpt": model.config.to_dict(), **(extra or {})})


def load_checkpoint(path: str | Path) -> tuple[GPT, Tokenizer, dict]:
    path = Path(path)
    require_files(path)
    try:
        meta = json.loads((path / CONFIG).read_text())
        model = GPT(GPTConfig(**meta["gpt"]))
        state = load_file(path / WEIGHTS)
        state["head.weight"] = state["wte.weight"]
        model.load_state_dict(state)
    except Exception as e:  # noqa: BLE001 (safetensors' own error type included: any failure is a bad file)
        raise unloadable(path, e) from None
    model.eval()
    return model, Tokenizer.load(path / VOCAB), meta


def extend_vocabulary(model: GPT, tok: Tokenizer, new_symbols: list[str]) -> tuple[GPT, Tokenizer]:
    """Add symbols (e.g. the NO-MACRO action when transferring a MACRO model); old rows are kept."""
    missing = [s for s in new_symbols if s not in tok.index]
    if not missing:
        return model, tok
    new_tok = Tokenizer(tok.vocab + sorted(missing))
    cfg = GPTConfig(**{**model.config.to_dict(), "vocab_size": len(new_tok)})
    bigger = GPT(cfg)
    state = model.state_dict()
    with torch.no_grad():
        w = bigger.wte.weight
        w[: len(tok)] = state["wte.weight"]
        state["wte.weight"] = w.clone()
        state["head.weight"] = state["wte.weight"]
    bigger.load_state_dict(state)
    return bigger, new_tok


def extend_positions(model: GPT, block_size: int) -> GPT:
    """A longer context (transfer to a domain with longer plans, e.g. open-loop MACRO -> NO-MACRO): the
    known position embeddings are kept, the new ones start as the new model's random initialisation."""
    if block_size <= model.config.block_size:
        return model
    bigger = GPT(GPTConfig(**{**model.config.to_dict(), "block_size": block_size}))
    state = model.state_dict()
    with torch.no_grad():
        w = bigger.wpe.weight.clone()
        w[: model.config.block_size] = state["wpe.weight"]
        state["wpe.weight"] = w
    bigger.load_state_dict(state)
    return bigger
