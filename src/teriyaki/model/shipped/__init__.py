"""Models shipped inside the package, and how to pick one.

Layout: `shipped/DOMAIN/` holds the sequence model of a built-in domain, `shipped/relational/DOMAIN/`
its relational model. A built-in name with both plans with the sequence model where it knows every
object of the problem (it is the better one on the paper's 4-link test set) and with the relational
model otherwise (another number of links, other object names); a built-in with only one uses it.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from ...domains import domain_tag, is_joint_bar
from ...pddl import DomainModel, Task, TeriyakiError
from ..arch import checkpoint_arch, checkpoint_setting
from ..open_loop import OpenLoopPlanner
from ..planner import NeuralPlanner

SHIPPED = Path(__file__).parent
AUTO = "auto"  # fallback planner: bfs (optimal) for the sequence model, gbfs for relational models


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
        return _load(Path(model_path), domain, fallback, **kw)
    if open_loop:
        path = shipped_open_loop(str(domain_spec))
        if path is None:
            raise TeriyakiError(f"{domain_spec}: no shipped open-loop model; pass --model PATH")
        return _load(path, domain, fallback, **kw)
    sequence, relational = shipped_model(str(domain_spec)), shipped_relational(str(domain_spec))
    if sequence is None and relational is None:
        raise TeriyakiError(f"{domain_spec}: no shipped model for this domain; pass --model PATH")
    if sequence is not None and relational is not None:
        mask = kw.get("mask", True)
        rel_kw = {k: v for k, v in kw.items() if k != "mask"}
        return RoutingPlanner(_load(sequence, domain, fallback, **kw),
                              (lambda: _load(relational, domain, fallback, **rel_kw)) if mask else None)
    return _load(sequence or relational, domain, fallback, **kw)


def _load(path: Path, domain: DomainModel, fallback: str | None, **kw):
    if kw.get("max_steps") is None:  # each family has its own default bound
        kw.pop("max_steps", None)
    if checkpoint_arch(path) == "relational":
        from ..relational import RelationalPlanner  # noqa: PLC0415 (torch: only when a relational model is used)

        planner = RelationalPlanner.load(path, fallback="gbfs" if fallback == AUTO else fallback, **kw)
        planner.net.vocab.check_domain(domain, str(path))
        return planner
    kw.pop("search", None)  # the sequence model has no value-guided search
    family = OpenLoopPlanner if checkpoint_setting(path) == "open-loop" else NeuralPlanner
    planner = family.load(path, fallback="bfs" if fallback == AUTO else fallback, **kw)
    if is_joint_bar(domain):  # one model may know both joint_bar variants: the tag says which one
        planner.tag = domain_tag(domain)
    if planner.tag not in planner.tok.index:
        raise TeriyakiError(f"{path}: model has no domain tag {planner.tag}")
    return planner


class RoutingPlanner:
    """The sequence model for problems whose every object it knows, the relational model for the rest.
    The relational model (torch) is loaded at its first use, so the paper's problems never import torch."""

    def __init__(self, sequence: NeuralPlanner, relational: Callable[[], object] | None) -> None:
        self.sequence, self._load_relational, self._relational = sequence, relational, None

    @property
    def relational(self):
        if self._relational is None and self._load_relational is not None:
            self._relational = self._load_relational()
        return self._relational

    def choose(self, task: Task):
        if all(o in self.sequence.tok.index for o in task.objects) or self.relational is None:
            return self.sequence
        return self.relational

    def plan(self, task: Task, state: int | None = None):
        return self.choose(task).plan(task, state)
