"""`teriyaki learn DK DOMAIN TASK...`: the IPC 2023 learning track's learner entry point.

The training tasks are solved by the pipeline's planners (the teacher: the cheaper valid plan of `ff`
-- lazy greedy search with the FF heuristic -- and, when installed, Fast Downward lama-first, each under
a time limit, with redundant actions removed), the relational model is
trained on their (state, action) pairs, and the domain knowledge DK (one safetensors file holding
the weights and, in its metadata, the model's config) is rewritten atomically after every epoch.
SIGTERM or Ctrl-C ends training after the current step, and the DK then on disk is the latest
complete one.
"""

from __future__ import annotations

import math
import random
import signal
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures import TimeoutError as TeacherTimeout
from pathlib import Path

import torch
from tqdm import tqdm

from ..model.pairs import Pair
from ..model.relational.checkpoint import save_dk
from ..model.relational.graph import Vocabulary
from ..model.relational.labels import LabelledPlan
from ..model.relational.network import RelationalConfig, RelationalNet
from ..model.relational.train import samples_of, train_step
from ..pddl import Task, TeriyakiError, load_domain, load_problem
from ..pddl.plan import Step
from ..pddl.validate import validate
from ..planners import PLANNERS, NoPlan, PlannerTimeout
from ..planners.bfs import optimal_actions
from ..planners.external import fast_downward_driver
from ..planners.postprocess import eliminate_redundant
from .config import LearnConfig

Named = list[tuple[str, tuple]]  # actions as (name, args): what crosses the process boundary


def _solve(domain_file: str, task_file: str, teacher_time: float,
           optimal_time: float = 0.0) -> tuple[str, Named | None, str, list[Named] | None]:
    """The cheapest valid plan our teachers find for one task (run in a worker process), and per step every optimal
    action where known. With `optimal_time`: an optimal plan if one is found that fast, every action on some
    shortest path as the step's labels (`bfs.optimal_actions`; under costs that differ, uniform-cost search's one
    plan); else the cheaper of ff's and lama-first's."""
    domain = load_domain(domain_file)
    task = Task(domain, load_problem(task_file, domain))
    if optimal_time > 0:
        found = _optimal(task, optimal_time)
        if found is not None:
            plan, choices = found
            if validate(task, [Step(a.name, a.args) for a in plan]).valid:
                named = None if choices is None else [[(a.name, a.args) for a in c] for c in choices]
                return task_file, [(a.name, a.args) for a in plan], "bfs", named
    best, used = None, ""
    teachers = ["ff"] + (["fd"] if fast_downward_driver() is not None else [])
    for name in teachers:
        try:
            plan = PLANNERS[name](task, time_limit=teacher_time).plan
        except (PlannerTimeout, NoPlan, TeriyakiError):
            continue
        if plan is not None:
            plan = eliminate_redundant(task, plan, time_limit=teacher_time)
        if plan is not None and validate(task, [Step(a.name, a.args) for a in plan]).valid:
            if best is None or _cost(task, plan) < _cost(task, best):
                best, used = plan, name
    return task_file, None if best is None else [(a.name, a.args) for a in best], used, None


def _optimal(task: Task, seconds: float) -> tuple[list, list | None] | None:
    """(optimal plan, every optimal action per step or None) within `seconds`, or None."""
    try:
        if task.metric and len({a.cost for a in task.actions}) > 1:  # step counts are not costs here
            plan = PLANNERS["bfs"](task, time_limit=seconds).plan
            return None if plan is None else (plan, None)
        found = optimal_actions(task, time_limit=seconds)
    except (PlannerTimeout, NoPlan, TeriyakiError):
        return None
    return found


def _cost(task: Task, plan: list) -> tuple[float, int]:
    """What the teacher's plans are compared by: cost where the task has a metric (then length), else length."""
    return (sum(a.cost for a in plan) if task.metric else len(plan), len(plan))


def learn(cfg: LearnConfig, progress: bool = True) -> dict:
    """Solve the training tasks with the teachers, train the relational model on their plans within the time budget,
    and write the DK file atomically; returns a summary."""
    t0 = time.perf_counter()
    torch.set_num_threads(cfg.threads or 1)
    torch.manual_seed(cfg.seed)
    domain = load_domain(cfg.domain)
    tasks = {str(f): Task(domain, load_problem(f, domain)) for f in cfg.tasks}  # bad input fails here, first
    with _StopFlag() as stop:  # from here on SIGTERM / Ctrl-C end the run with a readable DK
        pairs, labels, teachers = _teach(cfg, tasks, stop, progress, t0 + cfg.time_budget * cfg.teacher_share)
        if not pairs and not stop.set:
            raise TeriyakiError(f"{cfg.domain}: no training task was solved by the teacher within "
                                f"{cfg.teacher_time} s")
        net = RelationalNet(Vocabulary.of_domain(domain), RelationalConfig(cfg.hidden, cfg.iterations))
        samples = samples_of(pairs, net.vocab, cfg.max_actions, cfg.seed, labels)
        meta = {"tag": domain.name.upper(), "domain_name": domain.name, "train_tasks": len(cfg.tasks),
                "solved_tasks": sum(teachers.values()), "trained_tasks": len(pairs), "teachers": teachers,
                "samples": len(samples), "seed": cfg.seed, "teacher_seconds": round(time.perf_counter() - t0, 1)}
        epoch, step, loss = _fit(cfg, net, samples, meta, stop, progress, t0)
    return {**meta, "epochs": epoch, "steps": step, "train_loss": loss, "stopped": stop.set,
            "teacher_costs": [_cost(p.task, p.plan)[0] for p in pairs],
            "seconds": round(time.perf_counter() - t0, 1)}


def _teach(cfg: LearnConfig, tasks: dict[str, Task], stop: _StopFlag, progress: bool,
           deadline: float) -> tuple[list[Pair], list[LabelledPlan], dict]:
    """Teacher plans (and their labels) for the tasks, in order, until `deadline` (floortile's teachers alone would
    otherwise spend the whole budget and leave an untrained DK); see `_optimal_only` for the ones left out."""
    pairs, labels, teachers, sources = [], [], {}, []
    with ProcessPoolExecutor(max_workers=max(1, cfg.workers)) as pool:
        jobs = [pool.submit(_solve, str(cfg.domain), f, cfg.teacher_time, cfg.optimal_time) for f in tasks]
        for job in tqdm(jobs, desc="teacher", disable=not progress, file=sys.stderr):
            try:
                if stop.set:
                    raise TeacherTimeout
                f, plan, used, choices = job.result(timeout=max(0.0, deadline - time.perf_counter()))
            except TeacherTimeout:
                pool.shutdown(wait=True, cancel_futures=True)
                break
            if plan is not None:
                task = tasks[f]
                actions = [task.find_action(n, a) for n, a in plan]
                pairs.append(Pair(Path(f).stem, task, actions))
                labels.append(LabelledPlan(actions, None if choices is None else
                                           [[task.find_action(n, a) for n, a in c] for c in choices]))
                teachers[used] = teachers.get(used, 0) + 1
                sources.append(used)
    pairs, labels = _optimal_only(cfg, pairs, labels, sources)
    return pairs, labels, teachers


def _optimal_only(cfg: LearnConfig, pairs: list[Pair], labels: list[LabelledPlan],
                  sources: list[str]) -> tuple[list[Pair], list[LabelledPlan]]:
    """Where at least `cfg.optimal_only` of the solved tasks have optimal labels, the others are left out: the
    satisficing teachers' plans contradict them (a detour labelled right). Measured with tasks at the example's size
    and twice it: logistics00 182 bfs and 18 ff-taught tasks, train loss 0.06, the policy alone plans 6 of the
    suite's 28 tasks; driverlog 187 and 13, loss 0.22, 7 of 20 (see docs/byo_domain.md)."""
    optimal = [i for i, used in enumerate(sources) if used == "bfs"]
    if not pairs or len(optimal) == len(pairs) or len(optimal) < cfg.optimal_only * len(pairs):
        return pairs, labels
    return [pairs[i] for i in optimal], [labels[i] for i in optimal]


def _fit(cfg: LearnConfig, net: RelationalNet, samples: list, meta: dict, stop: _StopFlag, progress: bool,
         t0: float) -> tuple[int, int, float]:
    """Epochs until `cfg.epochs`, the time budget or a stop signal; the DK is rewritten after each."""
    opt = torch.optim.AdamW(net.parameters(), lr=cfg.lr, weight_decay=1e-4)
    rng = random.Random(cfg.seed)
    total = cfg.epochs * max(1, math.ceil(len(samples) / cfg.batch_size))
    step, epoch, ema = 0, 0, 0.0
    order = list(range(len(samples)))
    bar = tqdm(total=total, desc="train", disable=not progress, file=sys.stderr)

    written = -1  # the step at which the DK was last written
    batch_s = write_s = 0.0  # the last batch's and the last write's seconds: what ending the run still costs

    def write() -> None:
        nonlocal written, write_s
        started = time.perf_counter()
        net.eval()
        save_dk(cfg.dk, net, {**meta, "epochs": epoch, "steps": step, "train_loss": round(ema, 4),
                              "learn_seconds": round(time.perf_counter() - t0, 1)})
        written, write_s = step, time.perf_counter() - started

    def over() -> bool:
        """Checked per batch (one epoch on elevators' samples took a minute): the run stops while one more batch and
        the last write still fit in the budget (checking the budget alone, elevators-sat11 learned in 900.4 s)."""
        return stop.set or time.perf_counter() - t0 + batch_s + write_s >= cfg.time_budget

    while samples and epoch < cfg.epochs and not over():
        net.train()
        rng.shuffle(order)
        for i in range(0, len(order), cfg.batch_size):
            if over():
                break
            for group in opt.param_groups:
                group["lr"] = cfg.lr * (0.1 + 0.45 * (1 + math.cos(math.pi * step / total)))
            started = time.perf_counter()
            loss = train_step(net, opt, [samples[j] for j in order[i:i + cfg.batch_size]], cfg.value_weight)
            batch_s = time.perf_counter() - started
            step += 1
            ema = loss if step == 1 else 0.98 * ema + 0.02 * loss
            bar.update(1)
            bar.set_postfix(loss=f"{ema:.4f}", refresh=False)
        else:
            epoch += 1
            write()
    bar.close()
    if written != step:  # stopped within an epoch (or before the first): the DK holds every step taken
        write()
    return epoch, step, round(ema, 4)


class _StopFlag:
    """SIGTERM / SIGINT set a flag instead of killing the process, so the DK is written whole."""

    def __init__(self) -> None:
        self.set = False
        self._old: dict[int, object] = {}

    def _handle(self, signum: int, frame: object) -> None:
        self.set = True

    def __enter__(self) -> _StopFlag:
        for sig in (signal.SIGTERM, signal.SIGINT):
            self._old[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc: object) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)
