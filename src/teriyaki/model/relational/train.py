"""`teriyaki train --arch relational`: imitation of the teacher's (state, action) pairs, plus a value head
trained on the teacher's remaining plan length. Growing training sets like the sequence model (a
snapshot, validation planning and a CSV row per size); several data sets (e.g. 4- and 5-link
joint_bar) may be pooled, as long as they share one domain.
"""

from __future__ import annotations

import math
import os
import random
import statistics
import sys
import time
from dataclasses import dataclass
from itertools import zip_longest
from pathlib import Path

import torch
import torch.nn.functional as F
from tqdm import tqdm

from ...pddl import TeriyakiError
from ...pddl.plan import Step
from ...pddl.validate import validate
from ..metrics import write_metrics
from ..pairs import Pair, load_pairs
from .checkpoint import load_relational, save_relational
from .config import RelationalTrainConfig
from .graph import ActionSet, Graph, TaskGraphs, Vocabulary, collate
from .labels import LabelCache, LabelledPlan, optimal_labels, teacher_labels
from .network import RelationalConfig, RelationalNet
from .planner import RelationalPlanner

CSV_FIELDS = ["train_pairs", "train_samples", "steps", "seconds", "train_loss", "val_action_acc",
              "greedy_valid_pct", "greedy_mean_steps", "search_valid_pct", "search_mean_steps", "teacher_mean_steps"]


@dataclass
class Sample:
    graph: Graph
    actions: ActionSet
    target: int  # index of the teacher's action among the applicable ones; -1 at the goal
    distance: int  # teacher's remaining plan length
    right: tuple[int, ...] = ()  # indices of every action that counts as right (empty: just `target`)


def samples_of(pairs: list[Pair], vocab: Vocabulary, max_actions: int | None = None, seed: int = 0,
               labels: list[LabelledPlan] | None = None) -> list[Sample]:
    """One sample per plan step (and one at the goal). With `max_actions`, a state with more applicable
    actions keeps the right ones and a random subset of the others (a sampled softmax): childsnack states
    have thousands, and scoring them all made one training step take seconds. `labels`: the plan and the
    right actions of each pair (`labels.optimal_labels`); default: the pair's own plan, one per step."""
    out, rng = [], random.Random(seed)
    for p, lab in zip(pairs, labels or teacher_labels(pairs)):
        task, graphs = p.task, TaskGraphs(vocab, p.task)
        s = task.init
        for i, a in enumerate(lab.plan):
            good = lab.choices[i] if lab.choices else [a]
            options = task.applicable_actions(s)
            if max_actions is not None and len(options) > max_actions:
                others = [o for o in options if o not in good]
                keep = max(0, max_actions - len(good))
                options = sorted([*good, *rng.sample(others, min(keep, len(others)))], key=lambda o: o.id)
            right = tuple(options.index(g) for g in good) if len(good) > 1 else ()
            out.append(Sample(graphs.encode(s), graphs.actions(options), options.index(a), len(lab.plan) - i, right))
            s = task.apply(s, a)
        out.append(Sample(graphs.encode(s), graphs.actions([]), -1, 0))
    return out


def batch_losses(net: RelationalNet, batch: list[Sample]) -> tuple[torch.Tensor, torch.Tensor, int, int]:
    """Policy loss (minus the log of the probability given to the right actions of each state), value loss,
    and how many states' top-scored action is a right one, of how many."""
    b = collate([x.graph for x in batch], [x.actions for x in batch])
    h, ctx = net.embed(b)
    scores = net.action_scores(b, h, ctx)
    owner = torch.zeros(b.n_actions, dtype=torch.long)
    for pos, _, graph in b.actions.values():
        owner[torch.from_numpy(pos)] = torch.from_numpy(graph)
    has = [i for i, x in enumerate(batch) if x.target >= 0]
    policy = torch.zeros(())
    correct = 0
    if has:
        peak = torch.full((b.n_graphs,), -1e9).scatter_reduce(0, owner, scores.detach(), "amax")
        z = torch.zeros(b.n_graphs).index_add_(0, owner, torch.exp(scores - peak[owner]))
        log_z = peak + torch.log(z.clamp_min(1e-30))
        # The right actions of each state, as (state, action position) pairs: log of the sum of their
        # probabilities, computed like log_z over the right actions only.
        rows = [(k, b.action_offsets[i] + j) for k, i in enumerate(has) for j in (batch[i].right or (batch[i].target,))]
        row_of = torch.tensor([r for r, _ in rows])
        pos = torch.tensor([q for _, q in rows])
        idx = torch.tensor(has)
        good = torch.zeros(len(has)).index_add_(0, row_of, torch.exp(scores[pos] - peak[idx][row_of]))
        log_good = peak[idx] + torch.log(good.clamp_min(1e-30))
        policy = (log_z[idx] - log_good).mean()
        best = torch.full((len(has),), -1e9).scatter_reduce(0, row_of, scores[pos].detach(), "amax")
        correct = int((peak[idx] <= best).sum())
    values = net.values(b, h, ctx)
    value = F.smooth_l1_loss(values, torch.tensor([float(x.distance) for x in batch]))
    return policy, value, correct, len(has)


def train_step(net: RelationalNet, opt: torch.optim.Optimizer, batch: list[Sample], value_weight: float) -> float:
    """One optimizer step on policy + value_weight * value loss; returns the loss."""
    policy, value, _, _ = batch_losses(net, batch)
    loss = policy + value_weight * value
    opt.zero_grad(set_to_none=True)
    loss.backward()
    torch.nn.utils.clip_grad_norm_(net.parameters(), 1.0)
    opt.step()
    return loss.item()


def train_relational(cfg: RelationalTrainConfig, progress: bool = True) -> list[dict]:
    torch.set_num_threads(cfg.threads or os.cpu_count() or 1)
    torch.manual_seed(cfg.seed)
    train_pairs, val_pairs, domain, sources = _load(cfg.data, cfg.eval_n)
    if len(train_pairs) < cfg.schedule[0]:
        raise TeriyakiError(f"{cfg.data[0]}: {len(train_pairs)} training pairs, schedule starts at {cfg.schedule[0]}")
    schedule = [n for n in cfg.schedule if n <= len(train_pairs)]
    train_pairs = train_pairs[:schedule[-1]]  # pairs no stage trains on are neither labelled nor encoded
    if cfg.init is not None:
        net, _ = load_relational(cfg.init)
        net.vocab.check_domain(domain, str(cfg.init))
    else:
        net = RelationalNet(Vocabulary.of_domain(domain), RelationalConfig(cfg.hidden, cfg.iterations))
    vocab = net.vocab
    t0 = time.perf_counter()
    labels, val_labels, label_stats = _labels(cfg, train_pairs, val_pairs, sources)
    samples = samples_of(train_pairs, vocab, labels=labels)
    starts, k = [], 0  # stage n trains on the samples of the first n pairs
    for lab in labels:
        starts.append(k)
        k += len(lab.plan) + 1
    starts.append(k)
    val_samples = samples_of(val_pairs, vocab, labels=val_labels)
    print(f"relational: {len(samples)} training samples from {len(train_pairs)} pairs in "
          f"{time.perf_counter() - t0:.1f} s", file=sys.stderr)
    out = Path(cfg.out)
    meta = {"tag": domain.name.upper(), "data": [str(d) for d in cfg.data], "seed": cfg.seed,
            "domain_name": domain.name, "schedule": schedule, "epochs": cfg.epochs, "batch_size": cfg.batch_size,
            "lr": cfg.lr, "value_weight": cfg.value_weight, "init": str(cfg.init) if cfg.init else None,
            "labels": label_stats}
    opt = torch.optim.AdamW(net.parameters(), lr=cfg.lr, weight_decay=1e-4)
    rows: list[dict] = []
    for n in schedule:
        t_stage = time.perf_counter()
        stage = samples[:starts[n]]
        steps, loss = _train_stage(net, opt, stage, cfg, n, progress)
        row = {"train_pairs": n, "train_samples": len(stage), "steps": steps,
               "seconds": round(time.perf_counter() - t_stage, 1), "train_loss": round(loss, 4),
               **_evaluate(net, val_samples, val_pairs)}
        save_relational(out / "snapshots" / f"n{n:05d}", net, {**meta, "train_pairs": n})
        rows.append(row)
        write_metrics(out / "metrics.csv", rows, CSV_FIELDS)
        print(f"[{n} pairs] " + ", ".join(f"{k}={v}" for k, v in row.items() if k != "train_pairs"), file=sys.stderr)
    save_relational(out, net, {**meta, "train_pairs": schedule[-1],
                               "train_seconds": round(time.perf_counter() - t0, 1)})
    return rows


def _labels(cfg: RelationalTrainConfig, train: list[Pair], val: list[Pair],
            sources: dict[int, Path]) -> tuple[list[LabelledPlan], list[LabelledPlan], dict]:
    """The teacher's labels, or with `cfg.optimal_labels` every optimal action (validation too, so that its
    action accuracy counts any optimal choice as right), searched once per data set (`labels.LabelCache`)."""
    if not cfg.optimal_labels:
        return teacher_labels(train), teacher_labels(val), {"kind": "teacher"}
    t0 = time.perf_counter()
    caches = {d: LabelCache(d, train[0].task.domain.text) for d in set(sources.values())}

    def of(pairs: list[Pair]) -> list[LabelCache]:
        return [caches[sources[id(p)]] for p in pairs]

    labels, stats = optimal_labels(train, cfg.label_time_limit, cfg.threads, of(train))
    val_labels, _ = optimal_labels(val, cfg.label_time_limit, cfg.threads, of(val))
    stats = {"kind": "optimal", **stats, "seconds": round(time.perf_counter() - t0, 1)}
    print("relational labels: " + ", ".join(f"{k}={v}" for k, v in stats.items()), file=sys.stderr)
    return labels, val_labels, stats


def _load(data: list[Path], eval_n: int) -> tuple[list[Pair], list[Pair], object, dict[int, Path]]:
    """Training pairs of every data set, interleaved (so every stage sees each), validation pairs, and the
    data set of each pair (by the pair's id())."""
    trains, vals, domain, sources = [], [], None, {}
    for d in data:
        tr, _ = load_pairs(d, "train")
        va, _ = load_pairs(d, "validation", limit=max(1, eval_n // len(data)))
        sources.update({id(p): Path(d) for p in (*tr, *va)})
        dom = tr[0].task.domain if tr else None
        if domain is None:
            domain = dom
        elif dom is not None and (dom.name, set(dom.actions)) != (domain.name, set(domain.actions)):
            raise TeriyakiError(f"{d}: data sets for one relational model must share a domain "
                                f"({dom.name} vs {domain.name})")
        trains.append(tr)
        vals += va
    if domain is None:
        raise TeriyakiError(f"{data[0]}: no training pairs")
    merged = [p for group in zip_longest(*trains) for p in group if p is not None]
    return merged, vals, domain, sources


def _train_stage(net: RelationalNet, opt: torch.optim.Optimizer, samples: list[Sample], cfg: RelationalTrainConfig,
                 n: int, progress: bool) -> tuple[int, float]:
    net.train()
    rng = random.Random(cfg.seed * 1000 + n)
    total = max(1, int(cfg.epochs * math.ceil(len(samples) / cfg.batch_size)))
    warmup = min(100, total // 10 + 1)
    bar = tqdm(total=total, desc=f"train {n} pairs", disable=not progress, file=sys.stderr)
    step, ema = 0, None
    order = list(range(len(samples)))
    while step < total:
        rng.shuffle(order)
        for i in range(0, len(order), cfg.batch_size):
            if step >= total:
                break
            lr = cfg.lr * min(1.0, (step + 1) / warmup) * (0.1 + 0.45 * (1 + math.cos(math.pi * step / total)))
            for group in opt.param_groups:
                group["lr"] = lr
            loss = train_step(net, opt, [samples[j] for j in order[i:i + cfg.batch_size]], cfg.value_weight)
            step += 1
            ema = loss if ema is None else 0.98 * ema + 0.02 * loss
            bar.update(1)
            bar.set_postfix(loss=f"{ema:.4f}", refresh=False)
    bar.close()
    net.eval()
    return total, float(ema or 0.0)


@torch.no_grad()
def _evaluate(net: RelationalNet, val_samples: list[Sample], pairs: list[Pair]) -> dict:
    correct = count = 0
    for i in range(0, len(val_samples), 64):
        _, _, c, k = batch_losses(net, val_samples[i:i + 64])
        correct, count = correct + c, count + k
    out = {"val_action_acc": round(100.0 * correct / max(1, count), 2)}
    teacher = statistics.mean(len(p.plan) for p in pairs) if pairs else None
    for label, search in (("greedy", False), ("search", True)):
        planner = RelationalPlanner(net, fallback=None, search=search, search_expansions=2000, search_time_limit=10)
        ok, lengths = 0, []
        for p in pairs:
            stream = planner.plan(p.task)
            plan = list(stream)
            good = stream.summary.reached_goal and validate(p.task, [Step(a.name, a.args) for a in plan]).valid
            ok += good
            if good:
                lengths.append(len(plan))
        out[f"{label}_valid_pct"] = round(100.0 * ok / max(1, len(pairs)), 2)
        out[f"{label}_mean_steps"] = round(statistics.mean(lengths), 3) if lengths else None
    out["teacher_mean_steps"] = round(teacher, 3) if teacher is not None else None
    return out
