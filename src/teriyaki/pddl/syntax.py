"""Reading PDDL into the lifted model (`lifted.py`): domains from the disk cache or the `pddl` library,
problems by `quick_problem` or the library (`library_syntax.py`, imported only when needed: lark is ~85 ms
of a cold process).

The form is deliberately tiny (atoms, connectives, quantifiers, flat effects) so that grounding,
simulation and validation all walk one representation. Every construct we do not support is
rejected, with the file and line of the offending token.
"""

from __future__ import annotations

from pathlib import Path

from .errors import PDDLError, TeriyakiError
from .lifted import DomainModel, ProblemModel
from .parsers import domain_cache_get, domain_cache_put
from .quick_problem import read_problem

# ---------------------------------------------------------------- loading


def read_text(path: str | Path) -> str:
    """The text of a file; an unreadable file is a one-line TeriyakiError."""
    try:
        return Path(path).read_text()
    except OSError as e:
        raise PDDLError(f"cannot read file: {e.strerror}", path) from None
    except UnicodeDecodeError:
        raise PDDLError("not a text file", path) from None


def problem_files(folder: str | Path) -> list[Path]:
    """The problem files of a folder in name order: `*.pddl`, less a `domain*.pddl` kept beside them."""
    folder = Path(folder)
    files = sorted(f for f in folder.glob("*.pddl") if not f.name.startswith("domain"))
    if not files:
        raise TeriyakiError(f"{folder}: no problem files (*.pddl)")
    return files


def load_domain_text(text: str, file: str | Path | None = None) -> DomainModel:
    """Parse domain text (with the `pddl` library), or read it from the cross-process cache when the same
    text was parsed before."""
    file = str(file) if file is not None else None
    cached = domain_cache_get(text)
    if cached is not None:
        cached.file = file
        return cached
    from .library_syntax import parse_domain  # noqa: PLC0415 (lark: only when the cache cannot answer)

    model = parse_domain(text, file)
    domain_cache_put(text, model)
    return model


def load_problem_text(text: str, domain: DomainModel, file: str | Path | None = None) -> ProblemModel:
    """Parse problem text against `domain` (objects typed, facts checked against its predicates): the common
    shape by `quick_problem` (~10x faster), the rest, and every error, by the `pddl` library."""
    file = str(file) if file is not None else None
    quick = read_problem(text, domain, file)
    if quick is not None:
        return quick
    from .library_syntax import parse_problem  # noqa: PLC0415 (lark: only for the shapes quick_problem leaves)

    return parse_problem(text, domain, file)


def load_domain(path: str | Path) -> DomainModel:
    """Parse the domain file at `path`."""
    return load_domain_text(read_text(path), path)


def load_problem(path: str | Path, domain: DomainModel) -> ProblemModel:
    """Parse the problem file at `path` against `domain`."""
    return load_problem_text(read_text(path), domain, path)
