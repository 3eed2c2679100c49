"""What a server keeps between requests: parsed domains (their groundings inside) and loaded planners."""

from __future__ import annotations

import hashlib
import threading
from dataclasses import dataclass, field
from pathlib import Path

from ..domains import BUILTIN_DOMAINS, resolve_domain
from ..model.shipped import load_planner, shipped_model, shipped_relational
from ..names import FALLBACK_PLANNERS
from ..pddl import DomainModel, TeriyakiError, load_domain_text
from .config import Limits
from .tasks import build_task, template_problem

FALLBACKS = ("auto", *FALLBACK_PLANNERS)
MODEL_PREFIX = "teriyaki-"  # an OpenAI-style model id: teriyaki-<built-in domain>


@dataclass
class Registry:
    """Thread-safe: requests run in a thread pool. A domain is parsed once per distinct text (the
    grounding cache lives in the parsed domain); a planner is loaded once per model and options."""

    models: dict[str, Path] = field(default_factory=dict)  # name -> model folder (`--model NAME=DIR`)
    limits: Limits = field(default_factory=Limits)
    _domains: dict[str, DomainModel] = field(default_factory=dict)
    _planners: dict[tuple, object] = field(default_factory=dict)
    _lock: threading.Lock = field(default_factory=threading.Lock)

    def domain(self, spec: str) -> tuple[str, DomainModel]:
        """A built-in name, or PDDL text; returns (key, parsed domain)."""
        if spec in BUILTIN_DOMAINS:
            return spec, resolve_domain(spec)
        if spec.startswith(MODEL_PREFIX) and spec[len(MODEL_PREFIX):] in BUILTIN_DOMAINS:
            return self.domain(spec[len(MODEL_PREFIX):])
        if "(" not in spec:
            raise TeriyakiError(f"domain {spec!r}: not a built-in ({', '.join(BUILTIN_DOMAINS)}) nor PDDL text")
        key = hashlib.sha256(spec.encode()).hexdigest()
        with self._lock:
            if key not in self._domains:
                if len(self._domains) >= 64:
                    self._domains.clear()
                self._domains[key] = load_domain_text(spec, "domain")
            return key, self._domains[key]

    def planner(self, domain_key: str, domain: DomainModel, model: str | None, mask: bool = True,
                fallback: str | None = "auto", max_steps: int | None = None, search: bool = True):
        """The loaded planner for a request (loaded at first use, then shared), checked against the limits."""
        if fallback is not None and fallback not in FALLBACKS:
            raise TeriyakiError(f"fallback {fallback!r}: one of {', '.join(FALLBACKS)} or null")
        if max_steps is not None and not 0 < max_steps <= self.limits.plan_steps:
            raise TeriyakiError(f"max_steps {max_steps}: this server allows 1 to {self.limits.plan_steps}")
        path = None
        if model and not (model.startswith(MODEL_PREFIX) and model[len(MODEL_PREFIX):] == domain_key):
            if model not in self.models:
                raise TeriyakiError(f"model {model!r}: not loaded here (GET /v1/models lists them)")
            path = self.models[model]
        key = (domain_key, str(path), mask, fallback, max_steps, search)
        with self._lock:
            if key not in self._planners:
                spec = domain_key if domain_key in BUILTIN_DOMAINS else "user-domain"
                planner = load_planner(spec, domain, path, fallback=fallback, mask=mask, max_steps=max_steps,
                                       search=search)
                _set_fallback_limit(planner, self.limits.seconds)
                self._planners[key] = planner
            return self._planners[key]

    def preload(self) -> None:
        """Load the shipped models and ground the standard instances now, not at the first request."""
        for name in self.listed():
            if name["domain"] in BUILTIN_DOMAINS:
                key, domain = self.domain(name["domain"])
                self.planner(key, domain, None)
                if template_problem(domain) is not None:
                    build_task(domain, template_problem(domain))

    def listed(self) -> list[dict]:
        """The served models in OpenAI's /v1/models format."""
        out = [{"id": MODEL_PREFIX + d, "object": "model", "owned_by": "teriyaki", "domain": d}
               for d in BUILTIN_DOMAINS if shipped_model(d) or shipped_relational(d)]
        out += [{"id": name, "object": "model", "owned_by": "local", "path": str(path), "domain": None}
                for name, path in self.models.items()]
        return out


def model_tasks(folder: Path) -> tuple[str, dict[str, str]]:
    """A served model folder's domain text and its test tasks (name -> text): the folder's own `domain.pddl` and
    `tasks/` (the pipeline bundles them), else those of the pipeline run that made it (config.json's `pipeline`:
    its `domain.pddl` and `tasks/test`). One-line error where neither is there."""
    import json  # noqa: PLC0415

    places = [(folder / "domain.pddl", folder / "tasks")]
    config = folder / "config.json"
    if config.exists():
        made_by = json.loads(config.read_text()).get("pipeline")
        if made_by:
            run = Path(made_by).parent
            places.append((run / "domain.pddl", run / "tasks" / "test"))
    for domain, tasks in places:
        if domain.exists():
            found = sorted(tasks.glob("*.pddl")) if tasks.is_dir() else []
            return domain.read_text(), {f.stem: f.read_text() for f in found}
    raise TeriyakiError(f"{folder}: no domain.pddl in the model folder (nor in the pipeline run that made it)")


def _set_fallback_limit(planner, seconds: float) -> None:
    for p in (planner, getattr(planner, "sequence", None), getattr(planner, "relational", None)):
        if p is not None and hasattr(p, "fallback_time_limit"):
            p.fallback_time_limit = min(p.fallback_time_limit or seconds, seconds)
