"""PDDL text as a tree of lower-case tokens, each list knowing the line it opens on.

PDDL is case-insensitive (Fast Downward and VAL lower-case every token), so the tree is built from the
lower-cased text: `:INIT`, `DRIVER` and a problem naming domain `Depot` for `depot` all read. Comments
(`;` to the end of the line) are dropped. The builder is iterative, so a deep nest fails by rule (one line,
`MAX_DEPTH`) and never by the interpreter's recursion limit.
"""

from __future__ import annotations

import re

from .errors import PDDLError

MAX_DEPTH = 400  # nesting deeper than any real PDDL file; the readers that walk the tree recurse
# One pass over the whole text: newlines (to count lines), comments (dropped), parentheses, names (a `?` starts a
# new one: zenotravel writes `(aircraft?a)`).
_TOKEN = re.compile(r"\n|;[^\n]*|[()]|\?[^\s();?]*|[^\s();?]+")


class Node(list):
    """A parenthesised list of tokens (str) and nodes, with the 1-based line of its '('."""

    __slots__ = ("line", "trailing")

    def __init__(self, line: int) -> None:
        super().__init__()
        self.line = line
        self.trailing: PDDLError | None = None  # on the outermost form: text after it (see `check_trailing`)


class Stray(str):
    """A token where only '(' sections belong (directly inside `define`), with its line for the error."""

    line: int


def parse_tree(text: str, file: str | None) -> Node:
    """The one top-level list of `text` (a domain or a problem); anything else is a one-line PDDLError."""
    stack: list[Node] = [Node(1)]
    closed = 0  # the line where the outermost form closed
    lineno = 1
    top = stack[-1]
    for tok in _TOKEN.findall(text.lower()):
        c = tok[0]
        if c == "\n":
            lineno += 1
            continue
        if c == ";":
            continue
        if closed:  # text after the outermost form: one ')' too many inside it, which the readers' shape
            # checks usually find earlier in the file; if not, `check_trailing` reports it
            stack[0][0].trailing = PDDLError("syntax error: the outermost '(define ...' closes here, but text "
                                             "follows (one ')' too many?)", file, closed)
            return stack[0][0]
        if c == "(" and len(tok) == 1:
            if len(stack) > MAX_DEPTH:
                raise PDDLError(f"nested more than {MAX_DEPTH} levels deep", file, lineno)
            node = Node(lineno)
            top.append(node)
            stack.append(node)
            top = node
        elif c == ")" and len(tok) == 1:
            if len(stack) == 1:
                raise PDDLError("syntax error: ')' before any '('", file, lineno)
            stack.pop()
            top = stack[-1]
            if len(stack) == 1:
                closed = lineno
        else:
            if len(stack) == 1:
                raise PDDLError(f"syntax error: expected '(define ...)', found '{tok}'", file, lineno)
            if len(stack) == 2 and top:  # inside (define ...) only sections follow: keep the line
                tok = Stray(tok)
                tok.line = lineno
            top.append(tok)
    if len(stack) > 1:
        raise PDDLError(f"syntax error: unexpected end of file ({len(stack) - 1} '(' not closed; the last opens "
                        f"on line {stack[-1].line})", file, stack[-1].line)
    if not stack[0]:
        raise PDDLError("empty file: expected '(define ...)'", file, 1)
    return stack[0][0]


def check_trailing(tree: Node) -> None:
    """Raise the error of text after the outermost form, once the readers found nothing earlier."""
    if tree.trailing is not None:
        raise tree.trailing


def line_of(x: object, default: int | None = None) -> int | None:
    """The line of a node or a stray token (other tokens have none of their own: the caller passes its list's)."""
    return getattr(x, "line", default)
