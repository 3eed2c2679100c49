"""Models shipped inside the package, and how to pick one.

Layout: `shipped/DOMAIN/` holds the sequence model of a built-in domain, `shipped/relational/DOMAIN/`
its relational model. A built-in name with both plans with the sequence model where it knows every
object of the problem (it is the better one on the paper's 4-link test set) and with the relational
model otherwise (another number of links, other object names); a built-in with only one uses it.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from ...pddl import DomainModel, Task, TeriyakiError
from ..base import Planner, PlanStream
from ..families import AUTO, load_model

SHIPPED = Path(__file__).parent


def shipped_model(domain_name: str) -> Path | None:
    path = SHIPPED / domain_name
    return path if (path / "model.safetensors").exists() else None


def shipped_open_loop(domain_name: str) -> Path | None:
    path = SHIPPED / "open_loop" / domain_name
    return path if (path / "model.safetensors").exists() else None


def shipped_relational(domain_name: str) -> Path | None:
    path = SHIPPED / "relational" / domain_name
    return path if (path / "model.safetensors").exists() else None


def load_planner(domain_spec: str, domain: DomainModel, model_path: str | Path | None = None,
                 fallback: str | None = AUTO, open_loop: bool = False, **kw):
    """The model at `model_path`, or the shipped default(s) for a built-in domain; `open_loop`: the
    shipped open-loop model (the paper's setting) instead of the state-fed one."""
    if model_path:
        return load_model(Path(model_path), domain, fallback, **kw)
    if open_loop:
        path = shipped_open_loop(str(domain_spec))
        if path is None:
            raise TeriyakiError(f"{domain_spec}: no shipped open-loop model; pass --model PATH")
        return load_model(path, domain, fallback, **kw)
    sequence, relational = shipped_model(str(domain_spec)), shipped_relational(str(domain_spec))
    if sequence is None and relational is None:
        raise TeriyakiError(f"{domain_spec}: no shipped model for this domain; pass --model PATH")
    if sequence is not None and relational is not None:
        mask = kw.get("mask", True)
        rel_kw = {k: v for k, v in kw.items() if k != "mask"}
        return RoutingPlanner(load_model(sequence, domain, fallback, **kw),
                              (lambda: load_model(relational, domain, fallback, **rel_kw)) if mask else None)
    return load_model(sequence or relational, domain, fallback, **kw)


class RoutingPlanner(Planner):
    """The sequence model for problems whose every object it knows, the relational model for the rest.
    The relational model is loaded at its first use, so the paper's problems never load it."""

    def __init__(self, sequence: Planner, relational: Callable[[], Planner] | None) -> None:
        self.sequence, self._load_relational, self._relational = sequence, relational, None

    @property
    def relational(self) -> Planner | None:
        if self._relational is None and self._load_relational is not None:
            self._relational = self._load_relational()
        return self._relational

    def choose(self, task: Task) -> Planner:
        """The model that plans `task`."""
        if all(o in self.sequence.tok.index for o in task.objects) or self.relational is None:
            return self.sequence
        return self.relational

    def plan(self, task: Task, state: int | None = None) -> PlanStream:
        return self.choose(task).plan(task, state)
