"""The sequence model's training samples: one (state, goal) -> next action (or END) per plan step."""

from __future__ import annotations

import torch

from ...domains import domain_tag
from ..pairs import Pair
from .encoding import StepEncoder, vocabulary
from .tokenizer import END, Tokenizer

IGNORE = -100


def symbols_of(pairs: list[Pair]) -> set[str]:
    names: set[str] = set()
    for p in pairs[:1]:
        d = p.task.domain
        names |= set(vocabulary(list(d.actions), list(d.predicates), set())) | {domain_tag(d)}
    for p in pairs:
        names |= set(p.task.objects)
    return names


def encode_pairs(pairs: list[Pair], tok: Tokenizer, tag: str) -> list[tuple[list[int], list[int]]]:
    """(prompt ids, target ids) for every step of every plan, and END at the goal."""
    out = []
    end = [tok.index[END]]
    for p in pairs:
        enc = StepEncoder(tok, p.task, tag)
        s = p.task.init
        for a in p.plan:
            out.append((enc.prompt(s), enc.action(a)))
            s = p.task.apply(s, a)
        out.append((enc.prompt(s), end))
    return out


def to_tensors(samples: list[tuple[list[int], list[int]]], pad: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Inputs (N, L) and targets (N, L): targets are the next token on action positions, IGNORE elsewhere."""
    L = max(len(p) + len(t) for p, t in samples) - 1
    x = torch.full((len(samples), L), pad, dtype=torch.long)
    y = torch.full((len(samples), L), IGNORE, dtype=torch.long)
    for i, (p, t) in enumerate(samples):
        seq = p + t
        x[i, : len(seq) - 1] = torch.tensor(seq[:-1])
        y[i, len(p) - 1: len(seq) - 1] = torch.tensor(t)
    return x, y
