"""The relational network: message passing over atoms, a score for every applicable ground action,
and a value head (estimated steps to the goal) for the model-guided search.

Per iteration (weights shared across iterations, so more iterations can be run than were trained):
every atom p(o1..ok) sends each argument a message MLP_k([code(p), h_o1, ..., h_ok]); an object takes
the element-wise max of its messages (size-invariant: a 30-block state is not 'louder' than a
4-block one) and updates its embedding residually. An action a(o1..ok) of schema S is scored by
MLP_S([h_o1, ..., h_ok, max_o h_o, nullary atoms]). Everything is name-free, so a problem with more or
other objects than any training problem is just a bigger graph.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
import torch.nn as nn

from .graph import Batch, Vocabulary


@dataclass
class RelationalConfig:
    hidden: int = 64
    iterations: int = 6

    def to_dict(self) -> dict:
        return asdict(self)


def _mlp(inp: int, hidden: int, out: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(inp, hidden), nn.ReLU(), nn.Linear(hidden, out))


class RelationalNet(nn.Module):
    def __init__(self, vocab: Vocabulary, cfg: RelationalConfig) -> None:
        super().__init__()
        self.vocab, self.cfg = vocab, cfg
        d = cfg.hidden
        self.type_emb = nn.Embedding(len(vocab.types), d)
        self.code_emb = nn.Embedding(vocab.n_codes, d)
        arities = sorted({*vocab.predicates.values(), *(2 for _ in vocab.closures)} - {0})
        self.messages = nn.ModuleDict({str(k): _mlp((k + 1) * d, 2 * d, k * d) for k in arities})
        self.update = _mlp(3 * d, 2 * d, d)
        self.norm = nn.LayerNorm(d)
        self.heads = nn.ModuleDict({name: _mlp((k + 2) * d, 2 * d, 1) for name, k in vocab.schemas.items()})
        self.value_head = _mlp(3 * d, 2 * d, 1)

    def embed(self, b: Batch) -> tuple[torch.Tensor, torch.Tensor]:
        """Object embeddings (n_objects, d) and per-graph context (n_graphs, 2d)."""
        d = self.cfg.hidden
        t = torch.from_numpy  # the batch's arrays, without a copy
        h = self.type_emb(t(b.types))
        nullary = torch.zeros(b.n_graphs, d).index_add_(0, t(b.graph_of_nullary), self.code_emb(t(b.nullary)))
        graph_of_object = t(b.graph_of_object)
        nullary_per_object = nullary[graph_of_object]
        inputs = [(k, self.code_emb(t(codes)), t(args)) for k, (codes, args) in b.atoms.items()]
        for _ in range(self.cfg.iterations):
            msgs, targets = [], []
            for k, code, args in inputs:
                x = torch.cat((code, h[args].reshape(len(args), k * d)), dim=1)
                msgs.append(self.messages[str(k)](x).reshape(-1, d))
                targets.append(args.reshape(-1))
            agg = torch.zeros_like(h)
            if msgs:
                m, t = torch.cat(msgs), torch.cat(targets)
                agg = agg.scatter_reduce(0, t.unsqueeze(1).expand(-1, d), m, reduce="amax", include_self=False)
            h = self.norm(h + self.update(torch.cat((h, agg, nullary_per_object), dim=1)))
        pooled = torch.full((b.n_graphs, d), -1e4).scatter_reduce(
            0, graph_of_object.unsqueeze(1).expand(-1, d), h, reduce="amax", include_self=True)
        return h, torch.cat((pooled, nullary), dim=1)

    def action_scores(self, b: Batch, h: torch.Tensor, context: torch.Tensor) -> torch.Tensor:
        """One logit per action of the batch, in the order of the action sets given to `collate`."""
        scores = torch.zeros(b.n_actions)
        for name, (pos, args, graph) in b.actions.items():
            k = args.shape[1]
            x = torch.cat((h[torch.from_numpy(args)].reshape(len(args), k * self.cfg.hidden),
                           context[torch.from_numpy(graph)]), dim=1)
            scores = scores.index_put((torch.from_numpy(pos),), self.heads[name](x).squeeze(1))
        return scores

    def values(self, b: Batch, h: torch.Tensor, context: torch.Tensor) -> torch.Tensor:
        """Estimated steps to the goal per graph: a sum over objects (distances grow with size)."""
        total = torch.zeros(b.n_graphs, self.cfg.hidden).index_add_(0, torch.from_numpy(b.graph_of_object), h)
        return self.value_head(torch.cat((total / 8.0, context), dim=1)).squeeze(1)
