"""The relational network's forward pass in numpy, for planning without importing torch.

`import torch` is ~2 s of a cold `teriyaki plan-task`, while a greedy plan of an easy IPC task takes tens of
milliseconds: the competition's agile score counts a first plan within 1 s fully. Same arithmetic as
`network.RelationalNet` (float32, the same layer norm, max aggregation, heads) from the same safetensors
weights; tests check that both give the same scores and values and the same plans. Training stays on torch.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from safetensors import safe_open

from ...pddl import TeriyakiError
from ...planners.base import PlannerCancelled, current_token
from .graph import Batch, Vocabulary

try:  # the message layer's gathers and max in C (built by setup.py where a C compiler is present)
    from . import _mpcore
except ImportError:  # the numpy path below: same results, ~3x slower per greedy step on hard tasks
    _mpcore = None


def _layer_norm(x: np.ndarray, w: np.ndarray, b: np.ndarray) -> np.ndarray:
    mu = x.mean(-1, keepdims=True)
    var = ((x - mu) ** 2).mean(-1, keepdims=True)
    return (x - mu) / np.sqrt(var + 1e-5) * w + b


class _MLP:
    """Linear -> ReLU -> Linear, as `network._mlp`."""

    def __init__(self, w: dict[str, np.ndarray], prefix: str) -> None:
        self.w1, self.b1 = w[f"{prefix}.0.weight"].T.copy(), w[f"{prefix}.0.bias"]
        self.w2, self.b2 = w[f"{prefix}.2.weight"].T.copy(), w[f"{prefix}.2.bias"]

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return np.maximum(x @ self.w1 + self.b1, 0.0) @ self.w2 + self.b2


class _SegmentMax:
    """Row-wise max of values per segment id (0..n-1), rows of segments with no value `fill`; the sort of the
    segment ids is done once, since the targets of the messages stay the same over all iterations."""

    def __init__(self, segment: np.ndarray, n: int, fill: float) -> None:
        self.n, self.fill = n, fill
        self.order = np.argsort(segment, kind="stable")
        seg = segment[self.order]
        self.starts = np.flatnonzero(np.r_[True, seg[1:] != seg[:-1]]) if len(seg) else seg
        self.rows = seg[self.starts] if len(seg) else seg

    def __call__(self, values: np.ndarray) -> np.ndarray:
        out = np.full((self.n, values.shape[1]), self.fill, dtype=np.float32)
        if len(self.order):
            out[self.rows] = np.maximum.reduceat(values[self.order], self.starts, axis=0)
        return out


def _segment_max(values: np.ndarray, segment: np.ndarray, n: int, fill: float) -> np.ndarray:
    return _SegmentMax(segment, n, fill)(values)


def _gather_relu(table: np.ndarray, rows: np.ndarray, shares: list[np.ndarray], args: np.ndarray, compiled: bool,
                 out: np.ndarray | None = None) -> np.ndarray:
    """relu(table[rows] + shares[0][args[:, 0]] + ...), summed in that order: by `_mpcore` (into `out` if given)
    when `compiled`, else by numpy; the same float32 operations either way, so the same bits."""
    if compiled and shares:
        out = np.empty((len(rows), table.shape[1]), dtype=np.float32) if out is None else out
        _mpcore.gather_relu(out, table, rows, tuple(shares), args, table.shape[1])
        return out
    x = table[rows]
    for j, share in enumerate(shares):
        x += share[args[:, j]]
    return np.maximum(x, 0.0)


class NumpyRelationalNet:
    """`embed`, `action_scores` and `values` of `RelationalNet`, returning numpy arrays."""

    def __init__(self, vocab: Vocabulary, hidden: int, iterations: int, weights: dict[str, np.ndarray]) -> None:
        self.vocab, self.hidden, self.iterations = vocab, hidden, iterations
        self.use_compiled = True  # the C message layer where it was built (tests set False: the numpy path)
        w = {k: v.astype(np.float32) for k, v in weights.items()}
        self.type_emb, self.code_emb = w["type_emb.weight"], w["code_emb.weight"]
        self.messages = {int(k.split(".")[1]): _MLP(w, f"messages.{k.split('.')[1]}") for k in w
                         if k.startswith("messages.") and k.endswith(".0.weight")}
        self.update = _MLP(w, "update")
        self.norm_w, self.norm_b = w["norm.weight"], w["norm.bias"]
        self.heads = {k.split(".")[1]: _MLP(w, f"heads.{k.split('.')[1]}") for k in w
                      if k.startswith("heads.") and k.endswith(".0.weight")}
        self.value_head = _MLP(w, "value_head")

    def embed(self, b: Batch) -> tuple[np.ndarray, np.ndarray]:
        d = self.hidden
        h = self.type_emb[b.types]
        nullary = np.zeros((b.n_graphs, d), dtype=np.float32)
        np.add.at(nullary, b.graph_of_nullary, self.code_emb[b.nullary])
        nullary_per_object = nullary[b.graph_of_object]
        # The message MLP's first layer is linear in [code, h_o1, ..., h_ok]: computed as the code's share (once
        # per code) plus each argument's share (once per object, then gathered), it costs objects x d x 2d per
        # argument instead of atoms x (k+1)d x 2d (rovers hard p01: 46,000 atoms over 294 objects).
        inputs = []
        for k, (codes, args) in b.atoms.items():
            mlp = self.messages[k]
            table = self.code_emb @ mlp.w1[:d] + mlp.b1
            shares = [mlp.w1[d * (j + 1):d * (j + 2)] for j in range(k)]
            inputs.append((k, table, np.ascontiguousarray(codes, dtype=np.int64),
                           np.ascontiguousarray(args, dtype=np.int64), shares, mlp))
        compiled = self.compiled
        buffers: dict = {}
        if not compiled:
            targets = np.concatenate([a.reshape(-1) for *_, a, _, _ in inputs]) if inputs else np.zeros(0, np.int64)
            segment_max = _SegmentMax(targets, len(h), 0.0)
        token = current_token()  # a plan stream's cancel: one pass over a large graph takes ~0.1 s
        for _ in range(self.iterations):
            if token is not None and token.is_set():
                raise PlannerCancelled("cancelled")
            agg = self._messages_compiled(h, inputs, buffers) if compiled else segment_max(self._messages(h, inputs))
            h = _layer_norm(h + self.update(np.concatenate((h, agg, nullary_per_object), axis=1)), self.norm_w,
                            self.norm_b).astype(np.float32)
        pooled = np.maximum(_segment_max(h, b.graph_of_object, b.n_graphs, -1e4), -1e4)
        return h, np.concatenate((pooled, nullary), axis=1)

    @property
    def compiled(self) -> bool:
        """Whether this pass runs on `_mpcore` (built, and not switched off)."""
        return _mpcore is not None and self.use_compiled

    def _messages(self, h: np.ndarray, inputs: list) -> np.ndarray:
        """Every atom's message to each of its arguments, in the order of `targets` (numpy path)."""
        msgs = []
        for _k, table, codes, args, shares, mlp in inputs:
            x = _gather_relu(table, codes, [h @ wj for wj in shares], args, compiled=False)
            msgs.append((x @ mlp.w2 + mlp.b2).reshape(-1, self.hidden))
        return np.concatenate(msgs) if msgs else np.zeros((0, self.hidden), np.float32)

    def _messages_compiled(self, h: np.ndarray, inputs: list, buffers: dict) -> np.ndarray:
        """The same messages max-aggregated per object by `_mpcore` (the product by w2 stays in BLAS). The
        buffers live across iterations: fresh arrays of atoms x 128 floats cost more in page faults than the
        gather itself (blocksworld hard p07: 3 ms against 0.4 ms per pass)."""
        agg = np.full((len(h), self.hidden), -np.inf, dtype=np.float32)
        for k, table, codes, args, shares, mlp in inputs:
            if k not in buffers:
                buffers[k] = (np.empty((len(codes), table.shape[1]), dtype=np.float32),
                              np.empty((len(codes), mlp.w2.shape[1]), dtype=np.float32))
            x, m = buffers[k]
            _gather_relu(table, codes, [h @ wj for wj in shares], args, compiled=True, out=x)
            _mpcore.scatter_max(agg, np.matmul(x, mlp.w2, out=m), mlp.b2, args, k, self.hidden)
        agg[np.isneginf(agg)] = 0.0  # torch's scatter_reduce(amax, include_self=False) into zeros: no message -> 0
        return agg

    def action_scores(self, b: Batch, h: np.ndarray, context: np.ndarray) -> np.ndarray:
        """The head's first layer is linear in [h_a1, ..., h_ak, context], so it is computed as each argument's
        share per object and the context's share per graph, gathered and summed per action (the message layer's
        trick): childsnack hard scores 207,668 actions a step, 17 GFLOP as one product, ~0.1 GFLOP this way.
        Same function; float rounding differs from the concatenated product in the last bits."""
        scores = np.zeros(b.n_actions, dtype=np.float32)
        d = self.hidden
        for name, (pos, args, graph) in b.actions.items():
            mlp, k = self.heads[name], args.shape[1]
            table = context @ mlp.w1[k * d:] + mlp.b1  # (graphs, H): the context's share
            shares = [h @ mlp.w1[j * d:(j + 1) * d] for j in range(k)]
            x = _gather_relu(table, np.ascontiguousarray(graph, dtype=np.int64), shares,
                             np.ascontiguousarray(args, dtype=np.int64), compiled=self.compiled)
            scores[pos] = (x @ mlp.w2 + mlp.b2)[:, 0]
        return scores

    def values(self, b: Batch, h: np.ndarray, context: np.ndarray) -> np.ndarray:
        total = np.zeros((b.n_graphs, self.hidden), dtype=np.float32)
        np.add.at(total, b.graph_of_object, h)
        return self.value_head(np.concatenate((total / 8.0, context), axis=1))[:, 0]

    def eval(self) -> NumpyRelationalNet:  # the planner calls net.eval(), as on a torch module
        return self


def load_numpy_relational(path: str | Path) -> tuple[NumpyRelationalNet, dict]:
    """A single-file DK (`checkpoint.save_dk`) or a model folder, for inference in numpy."""
    path = Path(path)
    weights_file = path if path.is_file() else path / "model.safetensors"
    what = "a teriyaki domain knowledge file" if path.is_file() else "a loadable relational model"
    if not path.is_file():
        for name in ("model.safetensors", "config.json"):
            if not (path / name).exists():
                raise TeriyakiError(f"{path}: not a teriyaki model (missing {name})")
    try:
        with safe_open(str(weights_file), framework="numpy") as f:
            meta = json.loads((f.metadata() or {})["teriyaki"]) if path.is_file() else \
                json.loads((path / "config.json").read_text())
            weights = {k: f.get_tensor(k) for k in f.keys()}
        cfg = meta["relational"]
        return NumpyRelationalNet(Vocabulary.from_dict(meta["vocab"]), cfg["hidden"], cfg["iterations"],
                                  weights), meta
    except Exception as e:  # noqa: BLE001 (safetensors' own error type included: any failure is a bad file)
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise TeriyakiError(f"{path}: not {what} ({first})") from None
