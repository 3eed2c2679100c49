"""A tokenizer made for PDDL: one token per symbol (parenthesis, action, predicate, object, keyword).

The vocabulary is built from the domain (action and predicate names, constants) and the objects of
the problems it will see; it round-trips exactly on whitespace-normalised text:
`decode(encode(text)) == " ".join(symbols(text))`.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterable, Sequence
from pathlib import Path

from ...atomic import atomic_write_json
from ...pddl import TeriyakiError

PAD, BOS, END = "<pad>", "<bos>", "END"
KEYWORDS = (":goal", ":state", ":plan", "MACRO", "NO-MACRO", "(", ")")
_SYMBOL = re.compile(r"\(|\)|[^\s()]+")


def symbols(text: str) -> list[str]:
    return _SYMBOL.findall(text)


class Tokenizer:
    def __init__(self, vocab: Sequence[str]) -> None:
        self.vocab = list(vocab)
        self.index = {s: i for i, s in enumerate(self.vocab)}
        if len(self.index) != len(self.vocab):
            raise ValueError("duplicate symbols in vocabulary")
        self.pad, self.bos, self.end = self.index[PAD], self.index[BOS], self.index[END]
        self.open, self.close = self.index["("], self.index[")"]

    @classmethod
    def build(cls, names: Iterable[str]) -> Tokenizer:
        """Specials and keywords first, then the domain's and problems' names in sorted order."""
        fixed = [PAD, BOS, END, *KEYWORDS]
        return cls(fixed + sorted(set(names) - set(fixed)))

    def __len__(self) -> int:
        return len(self.vocab)

    def encode(self, text: str | Sequence[str]) -> list[int]:
        syms = symbols(text) if isinstance(text, str) else text
        try:
            return [self.index[s] for s in syms]
        except KeyError as e:
            raise TeriyakiError(f"symbol {e.args[0]!r} is not in the model's vocabulary (a model knows the objects "
                                "of the problems it was trained on)") from None

    def decode(self, ids: Iterable[int]) -> str:
        return " ".join(self.vocab[i] for i in ids)

    def save(self, path: str | Path) -> None:
        atomic_write_json(path, {"vocab": self.vocab})

    @classmethod
    def load(cls, path: str | Path) -> Tokenizer:
        return cls(json.loads(Path(path).read_text())["vocab"])
