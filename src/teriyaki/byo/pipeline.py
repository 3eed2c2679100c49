"""`teriyaki pipeline DOMAIN EXAMPLE... --out DIR`: from a domain file and one example task (or a few) to a trained,
evaluated model folder, with no code and no training tasks from the user.

The steps, each resumable (a step whose output is on disk with the same settings is skipped, so a run stopped by a
signal or the machine goes on where it stopped):

1. generate: distinct tasks by random walks from the examples (`domains.walks`; `--generator-cmd`: the field's own
   generator), split into training and held-out tasks (no overlap: all are distinct);
2. learn: the teachers (our `ff`, and Fast Downward's lama-first where installed) solve the training tasks, every
   plan is validated, and the relational model (the family for any domain and any number of objects) is trained
   on them (`ipc.learn`, within the time budget left);
3. evaluate: `plan-task` (policy, then search, best valid plan within the limit) on every held-out task and on the
   user's examples: solved, cost, whether the policy alone found the plan, time to the first action;

and the folder is a model folder that `plan --model DIR/model`, `serve --model NAME=DIR/model`, `simulate --problems
DIR/tasks/test --model DIR/model` (SPEM on the domain's own disturbances) and `plan-task DIR/learn.dk` take as they
are. The exact command and settings are in DIR/pipeline.json, the figures in DIR/summary.json.
"""

from __future__ import annotations

import json
import random
import shutil
import sys
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

from tqdm import tqdm

from ..atomic import atomic_write_json, atomic_write_text
from ..domains.command import CommandGenerator
from ..domains.walks import GENERATOR_VERSION, WalkSettings, generate_growing, goal_kind_factor
from ..ipc.config import LearnConfig
from ..pddl import Task, TeriyakiError, load_domain, load_problem
from .difficulty import EXAMPLE_GOAL_SHARE, calibrate, distribution, example_goal_tasks, object_count, teacher_cost

MODEL, DK = "model", "learn.dk"
DEFAULT_SCALES = (1.0, 2.0, 3.0)


@dataclass
class PipelineConfig:
    """Everything the pipeline does; the CLI passes what the user gave, the rest are these defaults."""

    domain: Path
    examples: list[Path]
    out: Path
    tasks: int = 200  # generated training tasks
    held_out: int = 20  # generated tasks kept out of training, to evaluate on
    seed: int = 0
    init_steps: tuple[int, int] = (0, 30)
    goal_steps: tuple[int, int] = (3, 40)
    goal_size: int | None = None
    # object counts x the example's, taking turns; None: `resolved_scales` decides
    scales: list[float] | None = None
    objects: list[tuple[str, int]] = field(default_factory=list)  # (type, count) for every scale
    generator_cmd: str | None = None  # instead of walks: a command printing one problem ({seed}, {size})
    sizes: list[str] = field(default_factory=lambda: ["1"])
    calibrate: bool = True  # goal walks lengthened until generated tasks cost the example's (off: --goal-steps given)
    time_budget: float = 900.0  # seconds for generation, teachers and training together (the 15 minutes)
    teacher_time: float = 10.0  # seconds per training task and teacher
    optimal_time: float = 2.0  # seconds for an optimal teacher plan (bfs) first: generated tasks are small
    eval_time: float = 10.0  # seconds per evaluated task (plan-task's limit)
    epochs: int = 40
    hidden: int = 64
    iterations: int = 6
    workers: int = 1
    threads: int | None = None

    def generation_key(self) -> dict:
        keys = ("domain", "examples", "tasks", "held_out", "seed", "init_steps", "goal_steps", "goal_size",
                "objects", "generator_cmd", "sizes", "calibrate")
        return {k: _plain(getattr(self, k)) for k in keys} | {"generator": GENERATOR_VERSION,
                                                               "scales": self.resolved_scales(),
                                                               "example_scales": [self.example_scales(e) for e in
                                                                                  self.examples]}

    def example_scales(self, example: Path) -> list[float]:
        """The goal kinds' growth factors for `example` (`WalkSettings.scale`): the scales given, else the ones that
        give 1, 2 and 3 times its objects (`goal_kind_factor`: more than that where the goal is about a small part of
        them, at most 6x)."""
        if self.scales or self.generator_cmd:
            return self.resolved_scales()
        return [round(goal_kind_factor(self.domain, example, f), 2) for f in DEFAULT_SCALES]

    def resolved_scales(self) -> list[float]:
        """The scales given, else 1, 2 and 3 times the example's goal kinds (issue 43: the generated distribution must
        reach beyond the example's size, to the larger tasks a user asks next; measured before with 1,2 on the suite
        (docs/byo_domain.md): zenotravel 8 -> 17 of 20 and depot 4 -> 8 of 22 with the policy alone, driverlog
        13 -> 11 of 20 and logistics00 15 -> 7 of 28). A generator command makes its own sizes."""
        if self.scales:
            return list(self.scales)
        return [1.0] if self.generator_cmd else list(DEFAULT_SCALES)


def run_pipeline(cfg: PipelineConfig, command: list[str] | None = None, progress: bool = True) -> dict:
    """The three steps into `cfg.out`; returns the summary written to summary.json."""
    t0 = time.perf_counter()
    out = cfg.out
    load_domain(cfg.domain)  # bad input fails here, before anything is written
    for e in cfg.examples:
        load_problem(e, load_domain(cfg.domain))
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_json(out / "pipeline.json", {"command": command or sys.argv, "config": _plain(asdict(cfg)),
                                              "scales": cfg.resolved_scales()})
    shutil.copyfile(cfg.domain, out / "domain.pddl")
    train, test = _generate(cfg, progress)
    gen_seconds = time.perf_counter() - t0
    learned = _learn(cfg, train, cfg.time_budget - gen_seconds, progress)
    _bundle(cfg, test)
    rows = _evaluate(cfg, test, progress)
    summary = {**_summarise(rows), "generated": len(train) + len(test), "train_tasks": len(train),
               "distribution": _distribution(cfg, learned, rows),
               "generate_seconds": round(gen_seconds, 1), "learn": learned,
               "learning_seconds": round(gen_seconds + learned.get("seconds", 0.0), 1),
               "model": str(out / MODEL), "commands": _commands(cfg)}
    atomic_write_json(out / "summary.json", summary)
    return summary


# ---------------------------------------------------------------- 1. generate
def _generate(cfg: PipelineConfig, progress: bool) -> tuple[list[Path], list[Path]]:
    manifest = cfg.out / "tasks" / "manifest.json"
    key = cfg.generation_key()
    if manifest.exists() and json.loads(manifest.read_text()).get("settings") == key:
        m = json.loads(manifest.read_text())
        return [cfg.out / p for p in m["train"]], [cfg.out / p for p in m["test"]]
    n = cfg.tasks + cfg.held_out
    texts: list[str] = []
    notes: list[str] = []

    def say(line: str) -> None:
        notes.append(line)
        print(f"teriyaki: {line}", file=sys.stderr)

    calibration, extra = [], []
    if cfg.generator_cmd:
        texts = CommandGenerator(cfg.domain, cfg.generator_cmd, cfg.sizes).generate(n, cfg.seed)
    else:  # every (example, scale) its share; each one's tasks are distinct, and across them the objects differ
        walks = {}
        for example in cfg.examples:
            settings = WalkSettings(cfg.init_steps, cfg.goal_steps, cfg.goal_size, 1.0, tuple(cfg.objects))
            if cfg.calibrate:
                settings, record = calibrate(cfg.domain, example, settings, cfg.seed, cfg.optimal_time + 2.0)
                calibration.append(record)
                if settings.goal_steps != cfg.goal_steps:
                    say(f"{example}: goal walks of {settings.goal_steps[0]}-{settings.goal_steps[1]} steps, so that "
                        f"generated tasks cost at least its {record['example_cost']:g}")
            walks[example] = settings
        sources = [(e, replace(walks[e], scale=f)) for e in cfg.examples for f in cfg.example_scales(e)]
        extra = example_goal_tasks(cfg.domain, sources, round(EXAMPLE_GOAL_SHARE * cfg.tasks), cfg.seed, say)
        n -= len(extra)
        share = [n // len(sources) + (i < n % len(sources)) for i in range(len(sources))]
        for (example, settings), k in zip(sources, share):
            texts += generate_growing(cfg.domain, example, settings, k, cfg.seed, say)
        texts = list(dict.fromkeys(texts))  # two examples alike may give one task twice
        random.Random(cfg.seed).shuffle(texts)  # sizes mixed in both splits
    if not texts:
        raise TeriyakiError(f"{cfg.examples[0]}: no task could be generated")
    return _write_tasks(cfg, texts, extra, n,
                        {"settings": key, "calibration": calibration, "notes": notes}, progress)


def _write_tasks(cfg: PipelineConfig, texts: list[str], extra: list[str], n: int, record: dict,
                 progress: bool) -> tuple[list[Path], list[Path]]:
    """The walks' tasks split into training and held-out tasks, `extra` (not solvable by construction, so never
    held out) into training; the manifest records both and `record`."""
    manifest = cfg.out / "tasks" / "manifest.json"
    for split in ("train", "test"):  # tasks of other settings go (simulate --problems reads the whole folder)
        shutil.rmtree(cfg.out / "tasks" / split, ignore_errors=True)
    width = len(str(len(texts) + len(extra)))
    # held-out tasks spread over the walks, in the share asked for where fewer tasks exist than were asked for
    n_held = min(cfg.held_out, round(len(texts) * cfg.held_out / max(n, 1))) if len(texts) > 1 else 0
    every = max(1, len(texts) // n_held) if n_held else 0
    held = set(range(every - 1, len(texts), every)[:n_held]) if every else set()
    train, test = [], []
    for i, text in enumerate(tqdm(texts + extra, desc="generate", disable=not progress, file=sys.stderr)):
        split = test if i in held else train
        rel = Path("tasks") / ("test" if i in held else "train") / f"task_{i + 1:0{width}d}.pddl"
        atomic_write_text(cfg.out / rel, text)
        split.append(str(rel))
    random.Random(cfg.seed).shuffle(train)  # the example's goal among the walks: a teacher cut short loses of both
    domain = load_domain(cfg.domain)
    objects = {rel: len(load_problem(cfg.out / rel, domain).objects) for rel in train + test}
    atomic_write_json(manifest, {**record, "train": train, "test": test, "objects": objects,
                                 "example_goal_tasks": len(extra)})
    return [cfg.out / p for p in train], [cfg.out / p for p in test]


# ---------------------------------------------------------------- 2. learn
def _learn(cfg: PipelineConfig, train: list[Path], budget: float, progress: bool) -> dict:
    record = cfg.out / "learn.json"
    settings = {"generation": cfg.generation_key(), **{k: getattr(cfg, k) for k in (
        "teacher_time", "optimal_time", "epochs", "hidden", "iterations", "time_budget")}}
    if record.exists() and (cfg.out / MODEL / "config.json").exists():
        done = json.loads(record.read_text())
        if done.get("settings") == settings:
            return done["summary"]
    if budget <= 0:
        raise TeriyakiError(f"--time-budget {cfg.time_budget:g}: spent on generating tasks before learning began")
    from ..ipc.learn import learn  # noqa: PLC0415 (torch: only when there is something to train)
    from ..model.relational.checkpoint import load_relational, save_relational  # noqa: PLC0415

    summary = learn(LearnConfig(dk=cfg.out / DK, domain=cfg.domain, tasks=train, teacher_time=cfg.teacher_time,
                                optimal_time=cfg.optimal_time,
                                time_budget=budget, epochs=cfg.epochs, hidden=cfg.hidden,
                                iterations=cfg.iterations, workers=cfg.workers, seed=cfg.seed,
                                threads=cfg.threads), progress=progress)
    net, meta = load_relational(cfg.out / DK)
    save_relational(cfg.out / MODEL, net, {k: v for k, v in meta.items() if k not in ("arch", "relational", "vocab")}
                    | {"pipeline": str(cfg.out / "pipeline.json")})
    atomic_write_json(record, {"settings": settings, "summary": summary})
    return summary


def _bundle(cfg: PipelineConfig, test: list[Path]) -> None:
    """The domain and the held-out tasks into the model folder, so that it stands alone: `serve --model NAME=DIR`
    shows them on the live page, wherever the folder is copied to."""
    atomic_write_text(cfg.out / MODEL / "domain.pddl", Path(cfg.domain).read_text())
    shutil.rmtree(cfg.out / MODEL / "tasks", ignore_errors=True)
    for path in test:
        atomic_write_text(cfg.out / MODEL / "tasks" / path.name, path.read_text())


# ---------------------------------------------------------------- 3. evaluate
def _evaluate(cfg: PipelineConfig, test: list[Path], progress: bool) -> list[dict]:
    from ..ipc.plan_task import plan_task  # noqa: PLC0415

    rows_file = cfg.out / "eval.jsonl"
    rows = {}
    if rows_file.exists() and (cfg.out / "learn.json").stat().st_mtime <= rows_file.stat().st_mtime:
        for line in rows_file.read_text().splitlines():
            row = json.loads(line)
            if row.get("eval_time") == cfg.eval_time:
                rows[row["task"]] = row
    else:
        rows_file.unlink(missing_ok=True)  # rows of an older model
    todo = [("held-out", p) for p in test] + [("example", p) for p in cfg.examples]
    for kind, path in tqdm(todo, desc="evaluate", disable=not progress, file=sys.stderr):
        if str(path) in rows:
            continue
        plans = cfg.out / "eval" / kind / path.stem
        plans.parent.mkdir(parents=True, exist_ok=True)
        r = plan_task(cfg.out / DK, cfg.domain, path, plans, time_limit=cfg.eval_time)
        row = {"task": str(path), "kind": kind, "solved": r.solved, "cost": r.cost, "steps": r.steps,
               "policy_alone": policy_alone(cfg.out / DK, cfg.domain, path, cfg.eval_time),
               "winner": r.winner, "seconds": round(r.seconds, 3), "first_action_s": r.first_action_s,
               "stop_reason": r.stop_reason, "eval_time": cfg.eval_time}
        rows[row["task"]] = row
        with rows_file.open("a") as f:
            f.write(json.dumps(row) + "\n")
    return list(rows.values())


def policy_alone(dk: Path, domain_file: Path, task_file: Path, seconds: float) -> bool:
    """Whether the greedy policy alone (no value search, no fallback) reaches the goal within `seconds`, with a valid
    plan: what learning achieved, apart from the search raced beside it (on small tasks `ff` is often first, so
    plan-task's own winner says little about the policy)."""
    from ..model.relational.numpy_net import load_numpy_relational  # noqa: PLC0415
    from ..model.relational.planner import RelationalPlanner  # noqa: PLC0415
    from ..pddl.validate import validate  # noqa: PLC0415

    domain = load_domain(domain_file)
    task = Task(domain, load_problem(task_file, domain))
    net, _ = load_numpy_relational(dk)
    planner = RelationalPlanner(net, fallback=None, search=False, deadline=time.perf_counter() + seconds)
    stream = planner.plan(task)
    plan = list(stream)
    return bool(stream.summary.reached_goal and validate(task, plan).valid)


def _distribution(cfg: PipelineConfig, learned: dict, rows: list[dict]) -> dict:
    """The generated tasks' teacher costs and object counts next to the examples': does the training distribution
    cover what the user will ask?"""
    m = json.loads((cfg.out / "tasks" / "manifest.json").read_text())
    examples = {}
    domain = load_domain(cfg.domain)
    for record in m.get("calibration") or []:
        examples[record["example"]] = {"cost": record["example_cost"], "objects": record["example_objects"]}
    for e in cfg.examples:
        if str(e) not in examples:
            task = Task(domain, load_problem(e, domain))
            examples[str(e)] = {"cost": teacher_cost(task, cfg.teacher_time), "objects": object_count(task)}
    held = [r["cost"] for r in rows if r["kind"] == "held-out" and r["solved"]]
    return {"examples": examples, "train_teacher_cost": distribution(learned.get("teacher_costs") or []),
            "held_out_cost": distribution(held), "objects": distribution(list(m.get("objects", {}).values())),
            "notes": m.get("notes", []), "calibration": m.get("calibration", [])}


def _summarise(rows: list[dict]) -> dict:
    out = {}
    for kind in ("held-out", "example"):
        mine = [r for r in rows if r["kind"] == kind]
        solved = [r for r in mine if r["solved"]]
        out[kind] = {"tasks": len(mine), "solved": len(solved),
                     "policy_alone": sum(r["policy_alone"] for r in solved),
                     "mean_cost": round(sum(r["cost"] for r in solved) / len(solved), 2) if solved else None}
    return out


def _commands(cfg: PipelineConfig) -> dict:
    d, m, e = cfg.out / "domain.pddl", cfg.out / MODEL, cfg.examples[0]
    return {"plan": f"teriyaki plan {d} {e} --model {m}",
            "plan_task": f"teriyaki plan-task {cfg.out / DK} {d} {e} plan --time-limit 60",
            "serve": f"teriyaki serve --model {Path(cfg.domain).stem}={m}",
            "simulate": f"teriyaki simulate --domain {d} --problems {cfg.out / 'tasks' / 'test'} --model {m} "
                        "--episodes 200 --disturbance-rate 0.2"}


def _plain(value: object) -> object:
    """Paths as strings, tuples as lists: what JSON keeps, so a settings record compares equal after a reload."""
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value
