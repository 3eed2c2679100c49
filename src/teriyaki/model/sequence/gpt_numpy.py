"""The GPT's forward pass in numpy, for planning without importing torch.

`import torch` is 1-1.7 s of a cold `teriyaki plan`, while the whole decode needs a few milliseconds:
the model is small (4 layers of 128 wide), so numpy does the same arithmetic as `gpt.GPT` (float32,
the same layer norm, exact GELU, attention over a key/value cache) from the same safetensors file.
Training and the relational models stay on torch; tests check both give the same logits and plans.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..arch import require_files, unloadable
from .tokenizer import Tokenizer

WEIGHTS, CONFIG, VOCAB = "model.safetensors", "config.json", "vocab.json"
NumpyCache = list[tuple[np.ndarray, np.ndarray]]  # per layer: keys, values (heads, tokens, head size)


def _layer_norm(x: np.ndarray, w: np.ndarray, b: np.ndarray) -> np.ndarray:
    mu = x.mean(-1, keepdims=True)
    var = ((x - mu) ** 2).mean(-1, keepdims=True)
    return (x - mu) / np.sqrt(var + 1e-5) * w + b


def _erf(x: np.ndarray) -> np.ndarray:
    """Abramowitz & Stegun 7.1.26 (|error| < 1.5e-7, below float32's resolution at these magnitudes)."""
    s = np.sign(x)
    a = np.abs(x)
    t = 1.0 / (1.0 + 0.3275911 * a)
    y = 1.0 - (((((1.061405429 * t - 1.453152027) * t) + 1.421413741) * t - 0.284496736) * t + 0.254829592) * t \
        * np.exp(-a * a)
    return s * y


_SQRT2 = np.float32(np.sqrt(2.0))  # a float32 scalar: a float64 one would run the whole GELU in float64 (2x)


def _gelu(x: np.ndarray) -> np.ndarray:
    return (0.5 * x * (1.0 + _erf(x / _SQRT2))).astype(np.float32)


class NumpyGPT:
    """Inference only: `step(tokens, cache)` -> (logits of the last token, extended cache)."""

    def __init__(self, config: dict, weights: dict[str, np.ndarray]) -> None:
        self.config = config
        self.n_layer, self.n_head, self.block_size = config["n_layer"], config["n_head"], config["block_size"]
        self.w = {k: v.astype(np.float32) for k, v in weights.items()}

    def step(self, tokens: list[int], cache: NumpyCache | None = None) -> tuple[np.ndarray, NumpyCache]:
        w, H = self.w, self.n_head
        start = cache[0][0].shape[1] if cache else 0
        T = len(tokens)
        if start + T > self.block_size:
            raise ValueError(f"sequence of {start + T} tokens exceeds block size {self.block_size}")
        x = w["wte.weight"][tokens] + w["wpe.weight"][start:start + T]
        C = x.shape[1]
        D = C // H
        # new token i (absolute position start + i) sees every cached key and the new ones up to itself
        visible = np.arange(start + T)[None, :] <= (start + np.arange(T))[:, None]
        out_cache = []
        for i in range(self.n_layer):
            p = f"blocks.{i}."
            h = _layer_norm(x, w[p + "ln1.weight"], w[p + "ln1.bias"])
            qkv = h @ w[p + "attn.qkv.weight"].T + w[p + "attn.qkv.bias"]
            q, k, v = (qkv[:, j * C:(j + 1) * C].reshape(T, H, D).transpose(1, 0, 2) for j in range(3))
            if cache:
                k = np.concatenate((cache[i][0], k), axis=1)
                v = np.concatenate((cache[i][1], v), axis=1)
            out_cache.append((k, v))
            att = (q @ k.transpose(0, 2, 1)) / np.float32(np.sqrt(D))
            att = np.where(visible[None], att, -np.inf)
            att = np.exp(att - att.max(-1, keepdims=True))
            att /= att.sum(-1, keepdims=True)
            y = (att @ v).transpose(1, 0, 2).reshape(T, C)
            x = x + y @ w[p + "attn.proj.weight"].T + w[p + "attn.proj.bias"]
            h = _layer_norm(x, w[p + "ln2.weight"], w[p + "ln2.bias"])
            h = _gelu(h @ w[p + "mlp.0.weight"].T + w[p + "mlp.0.bias"])
            x = x + h @ w[p + "mlp.2.weight"].T + w[p + "mlp.2.bias"]
        last = _layer_norm(x[-1], w["ln_f.weight"], w["ln_f.bias"])
        return last @ w["wte.weight"].T, out_cache  # the head is tied to the token embedding

    @staticmethod
    def truncate(cache: NumpyCache, n: int) -> NumpyCache:
        """The cache of the first `n` tokens (views: `step` copies when it extends them)."""
        return [(k[:, :n], v[:, :n]) for k, v in cache]


def load_numpy_checkpoint(path: str | Path) -> tuple[NumpyGPT, Tokenizer, dict]:
    """The same files as `checkpoint.load_checkpoint`, read with safetensors' numpy loader."""
    from safetensors.numpy import load_file  # noqa: PLC0415

    path = Path(path)
    require_files(path)
    try:
        meta = json.loads((path / CONFIG).read_text())
        model = NumpyGPT(meta["gpt"], load_file(path / WEIGHTS))
        expected = {"wte.weight", "wpe.weight", "ln_f.weight", "ln_f.bias"} | {
            f"blocks.{i}.{n}" for i in range(model.n_layer) for n in (
                "ln1.weight", "ln1.bias", "ln2.weight", "ln2.bias", "attn.qkv.weight", "attn.qkv.bias",
                "attn.proj.weight", "attn.proj.bias", "mlp.0.weight", "mlp.0.bias", "mlp.2.weight", "mlp.2.bias")}
        missing = expected - set(model.w)
        if missing:
            raise ValueError(f"missing tensors {sorted(missing)[:3]}")
    except Exception as e:  # noqa: BLE001 (safetensors' own error type included: any failure is a bad file)
        raise unloadable(path, e) from None
    return model, Tokenizer.load(path / VOCAB), meta
