"""`teriyaki train`: growing training sets (the paper's 500, 1000, ... 8000), a snapshot per size,
validity on the validation split after each, a CSV and a plot. Resumable; deterministic for a seed;
runs under `torchrun` (data parallel, gloo on CPU / nccl on GPU)."""

from __future__ import annotations

import csv
import math
import os
import sys
import time
from pathlib import Path

import torch
import torch.nn.functional as F
from tqdm import tqdm

from ...pddl import TeriyakiError
from ..metrics import planning_metrics, write_metrics
from ..pairs import load_pairs
from .checkpoint import extend_positions, extend_vocabulary, load_checkpoint, save_checkpoint
from .config import TrainConfig
from .data import IGNORE, encode_pairs, symbols_of, to_tensors
from .gpt import GPT, GPTConfig
from .open_loop import OpenLoopPlanner, encode_open_loop
from .open_loop_notes import OpenLoopNotesPlanner, encode_open_loop_notes
from .planner import NeuralPlanner
from .tokenizer import Tokenizer

# How each setting turns a plan into samples, how many samples a pair gives, and which planner it uses.
SETTINGS = {
    "state-fed": (encode_pairs, lambda pair: len(pair.plan) + 1, NeuralPlanner),  # one sample per step
    "open-loop": (encode_open_loop, lambda pair: 1, OpenLoopPlanner),  # the paper's: one sample per plan
    "open-loop-notes": (encode_open_loop_notes, lambda pair: 1, OpenLoopNotesPlanner),  # + the model's state notes
}


CSV_FIELDS = ["train_pairs", "mix_pairs", "train_samples", "steps", "seconds", "train_loss", "val_loss",
              "val_token_acc", "free_valid_pct", "free_mean_steps", "masked_no_fallback_valid_pct", "masked_mean_steps",
              "optimal_mean_steps"]


def _dist() -> tuple[int, int, torch.device]:
    """Rank, world size and device; under `torchrun` one process per GPU (nccl) or per CPU worker (gloo)."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if torch.cuda.is_available():
        device = torch.device("cuda", int(os.environ.get("LOCAL_RANK", "0")))
        torch.cuda.set_device(device)
    else:
        device = torch.device("cpu")
    if world > 1 and not torch.distributed.is_initialized():
        torch.distributed.init_process_group("nccl" if device.type == "cuda" else "gloo")
    return (torch.distributed.get_rank() if world > 1 else 0), world, device


def train(cfg: TrainConfig, progress: bool = True) -> list[dict]:
    if cfg.setting not in SETTINGS:
        raise TeriyakiError(f"setting {cfg.setting!r}: one of {', '.join(SETTINGS)}")
    encode, per_pair, planner_cls = SETTINGS[cfg.setting]
    rank, world, device = _dist()
    torch.set_num_threads(cfg.threads or os.cpu_count() or 1)
    torch.manual_seed(cfg.seed)
    out = Path(cfg.out)
    train_pairs, tag = load_pairs(cfg.data, "train")
    if len(train_pairs) < cfg.schedule[0]:
        raise TeriyakiError(f"{cfg.data}: {len(train_pairs)} training pairs, schedule starts at {cfg.schedule[0]}")
    schedule = [n for n in cfg.schedule if n <= len(train_pairs)]
    val_pairs, _ = load_pairs(cfg.data, "validation", limit=cfg.eval_n)

    mix_pairs, mix_tag = load_pairs(cfg.mix, "train", limit=cfg.mix_n) if cfg.mix else ([], tag)
    names = symbols_of(train_pairs + val_pairs) | symbols_of(mix_pairs) | {mix_tag}
    if cfg.init is not None:
        model, tok, _ = load_checkpoint(cfg.init)
        model, tok = extend_vocabulary(model, tok, sorted(names))
    else:
        tok = Tokenizer.build(names)
        model = None
    samples = encode(train_pairs, tok, tag)
    mix_samples = encode(mix_pairs, tok, mix_tag)
    block = max(len(p) + len(t) for p, t in samples + mix_samples) + 16
    if model is None:
        model = GPT(GPTConfig(len(tok), block_size=max(96, block), n_layer=cfg.n_layer, n_head=cfg.n_head,
                              n_embd=cfg.n_embd))
    else:
        model = extend_positions(model, block)
    val_x, val_y = to_tensors(encode(val_pairs[:cfg.eval_n], tok, tag), tok.pad)
    # per pair, where its samples start: stage k trains on the samples of the first n pairs
    starts, k = [], 0
    for p in train_pairs:
        starts.append(k)
        k += per_pair(p)
    starts.append(k)
    x_all, y_all = to_tensors(samples + mix_samples, tok.pad)
    x_mix, y_mix = x_all[len(samples):], y_all[len(samples):]

    meta = {"tag": tag, "tags": sorted({tag, mix_tag}), "data": str(cfg.data), "seed": cfg.seed,
            "setting": cfg.setting, "mix": str(cfg.mix) if cfg.mix else None, "mix_pairs": len(mix_pairs)}
    rows = _read_rows(out / "metrics.csv")
    done_sizes = {int(r["train_pairs"]) for r in rows}
    for n in schedule:
        snap = out / "snapshots" / f"n{n:05d}"
        if n in done_sizes and (snap / "model.safetensors").exists():
            model, tok, _ = load_checkpoint(snap)  # resume: this size is already trained
            continue
        t0 = time.perf_counter()
        model.to(device)
        ddp = torch.nn.parallel.DistributedDataParallel(model) if world > 1 else model
        m = starts[n]
        xs, ys = torch.cat((x_all[:m], x_mix)), torch.cat((y_all[:m], y_mix))
        steps, train_loss = _train_stage(ddp, xs, ys, cfg, rank, world, n, progress, device)
        model.cpu().eval()  # planning and checkpoints run on the CPU
        row = {"train_pairs": n, "mix_pairs": len(mix_pairs), "train_samples": len(xs), "steps": steps,
               "seconds": round(time.perf_counter() - t0, 1),
               "train_loss": round(train_loss, 4)}
        if rank == 0:
            row.update(_evaluate(model, tok, tag, val_x, val_y, val_pairs[:cfg.eval_n], planner_cls))
            save_checkpoint(snap, model, tok, {**meta, "train_pairs": n})
            rows.append(row)
            write_metrics(out / "metrics.csv", rows, CSV_FIELDS)
            _plot(out, rows)
            print(f"[{n} pairs] " + ", ".join(f"{k}={v}" for k, v in row.items() if k != "train_pairs"),
                  file=sys.stderr)
    if rank == 0:
        save_checkpoint(out, model, tok, {**meta, "train_pairs": schedule[-1]})
    return rows


def _train_stage(model, x: torch.Tensor, y: torch.Tensor, cfg: TrainConfig, rank: int, world: int, n: int,
                 progress: bool, device: torch.device) -> tuple[int, float]:
    model.train()
    g = torch.Generator().manual_seed(cfg.seed * 1000 + n)
    steps_per_epoch = math.ceil(len(x) / (cfg.batch_size * world))
    total = max(1, int(cfg.epochs * steps_per_epoch))
    opt = torch.optim.AdamW(model.parameters(), lr=cfg.lr, weight_decay=0.01, betas=(0.9, 0.98))
    warmup = min(200, total // 10 + 1)

    def lr_at(step: int) -> float:  # linear warm-up, then cosine down to a tenth
        if step < warmup:
            return cfg.lr * (step + 1) / warmup
        return cfg.lr * (0.1 + 0.45 * (1 + math.cos(math.pi * (step - warmup) / max(1, total - warmup))))

    bar = tqdm(total=total, desc=f"train {n} pairs", disable=not progress or rank != 0, file=sys.stderr)
    step, ema = 0, None
    while step < total:
        perm = torch.randperm(len(x), generator=g)
        for i in range(0, len(perm), cfg.batch_size * world):
            if step >= total:
                break
            idx = perm[i: i + cfg.batch_size * world][rank::world]
            xb, yb = x[idx], y[idx]
            width = int((yb != IGNORE).nonzero()[:, 1].max()) + 1  # trim padding columns
            xb, yb = xb[:, :width].to(device), yb[:, :width].to(device)
            logits, _ = model(xb)
            loss = F.cross_entropy(logits.reshape(-1, logits.shape[-1]), yb.reshape(-1), ignore_index=IGNORE)
            for group in opt.param_groups:
                group["lr"] = lr_at(step)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(model.parameters(), 1.0)
            opt.step()
            step += 1
            ema = loss.item() if ema is None else 0.98 * ema + 0.02 * loss.item()
            bar.update(1)
            bar.set_postfix(loss=f"{ema:.4f}", refresh=False)
    bar.close()
    return total, float(ema or 0.0)


@torch.no_grad()
def _evaluate(model: GPT, tok: Tokenizer, tag: str, vx: torch.Tensor, vy: torch.Tensor, pairs: list,
              planner_cls: type = NeuralPlanner) -> dict:
    losses, correct, count = [], 0, 0
    for i in range(0, len(vx), 256):
        logits, _ = model(vx[i:i + 256])
        yb = vy[i:i + 256]
        losses.append(F.cross_entropy(logits.reshape(-1, logits.shape[-1]), yb.reshape(-1), ignore_index=IGNORE,
                                      reduction="sum").item())
        keep = yb != IGNORE
        correct += int((logits.argmax(-1)[keep] == yb[keep]).sum())
        count += int(keep.sum())
    free = planning_metrics(planner_cls(model, tok, tag, mask=False, fallback=None), pairs)
    masked = planning_metrics(planner_cls(model, tok, tag, mask=True, fallback=None), pairs)
    r = lambda v: None if v is None else round(v, 3)  # noqa: E731
    return {"val_loss": r(sum(losses) / max(1, count)), "val_token_acc": r(100.0 * correct / max(1, count)),
            "free_valid_pct": r(free["valid_pct"]), "free_mean_steps": r(free["mean_steps"]),
            "masked_no_fallback_valid_pct": r(masked["valid_pct"]), "masked_mean_steps": r(masked["mean_steps"]),
            "optimal_mean_steps": r(masked["mean_optimal_steps"])}


def _read_rows(path: Path) -> list[dict]:
    if not path.exists():
        return []
    with open(path) as f:
        return list(csv.DictReader(f))


def _plot(out: Path, rows: list[dict]) -> None:
    """The paper's Figure 4: planning validity against training-set size."""
    try:
        import matplotlib  # noqa: PLC0415

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt  # noqa: PLC0415
    except ImportError:
        return
    xs = [int(r["train_pairs"]) for r in rows]
    fig, ax = plt.subplots(figsize=(6, 4))
    for key, label in [("free_valid_pct", "free generation"), ("masked_no_fallback_valid_pct", "masked, no fallback")]:
        ax.plot(xs, [float(r[key]) if r.get(key) not in (None, "") else float("nan") for r in rows], "o-",
                label=label)
    ax.set_xscale("log", base=2)
    ax.set_xticks(xs, [str(x) for x in xs])
    ax.set_xlabel("training pairs")
    ax.set_ylabel("valid plans on validation split (%)")
    ax.set_ylim(0, 100)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    tmp = out / ".validity.png.tmp.png"
    fig.savefig(tmp, dpi=120)
    plt.close(fig)
    os.replace(tmp, out / "validity.png")
