"""Reading PDDL into the lifted model (`lifted.py`): domains by `read_domain` (or from the disk cache of
parsed domains), problems by `read_problem`.

The model is deliberately small (atoms, connectives, quantifiers, flat effects, costs, axioms) so that
grounding, simulation and validation all walk one representation. Every construct we do not support is
refused with the file and line of the offending form; what is read anyway (a requirement used but not
declared) is said once per domain on stderr, as Fast Downward does.
"""

from __future__ import annotations

from pathlib import Path

from .errors import PDDLError, TeriyakiError
from .lifted import DomainModel, ProblemModel
from .parsers import domain_cache_get, domain_cache_put
from .read_domain import read_domain
from .read_problem import read_problem

_warned: set[tuple[str | None, str]] = set()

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
    files = sorted(f for f in folder.glob("*.pddl") if not f.name.lower().startswith("domain")
                   and not f.name.lower().endswith("-domain.pddl"))
    if not files:
        raise TeriyakiError(f"{folder}: no problem files (*.pddl)")
    return files


def load_domain_text(text: str, file: str | Path | None = None) -> DomainModel:
    """Parse domain text, or read it from the cross-process cache when the same text was parsed before."""
    file = str(file) if file is not None else None
    model = domain_cache_get(text)
    if model is not None:
        model.file = file
    else:
        model = read_domain(text, file)
        domain_cache_put(text, model)
    for w in model.warnings:
        if (file, w) not in _warned:  # once per file and process
            _warned.add((file, w))
            import logging  # noqa: PLC0415 (6 ms of a cold start otherwise; warnings are rare)

            logging.getLogger("teriyaki.pddl").warning("%s: warning: %s", file or "<domain>", w)
    return model


def load_problem_text(text: str, domain: DomainModel, file: str | Path | None = None) -> ProblemModel:
    """Parse problem text against `domain` (objects typed, facts checked against its predicates)."""
    return read_problem(text, domain, str(file) if file is not None else None)


def load_domain(path: str | Path) -> DomainModel:
    """Parse the domain file at `path`."""
    return load_domain_text(read_text(path), path)


def load_problem(path: str | Path, domain: DomainModel) -> ProblemModel:
    """Parse the problem file at `path` against `domain`."""
    return load_problem_text(read_text(path), domain, path)
