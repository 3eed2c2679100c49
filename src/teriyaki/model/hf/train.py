"""`teriyaki train --backend hf`: fine-tune a local causal language model on the paper's JSONL.

Each pair is the prompt's tokens then the completion's and the end-of-text token; the loss is on the
completion only (the model learns to write plans, not problems). Full fine-tuning, or LoRA adapters
through `peft` (`lora=True`; merged into the weights when saved, so `plan --backend hf` loads a plain
model). The result goes to a temporary folder beside `out` and is renamed over it when complete.
For a GPU: the same loop runs there when torch sees one (`device`); see docs/hf.md for a recipe.
"""

from __future__ import annotations

import json
import random
import shutil
import time
from dataclasses import asdict
from pathlib import Path

import torch

from ...pddl import TeriyakiError
from .config import HFTrainConfig
from .decoding import check_encodable
from .planner import load_hf


def _pairs(folder: Path, split: str, n: int | None) -> list[dict]:
    path = folder / f"{split}.jsonl"
    if not path.exists():
        raise TeriyakiError(f"{folder}: no {split}.jsonl (a folder made by `teriyaki dataset build`)")
    out = []
    for i, line in enumerate(path.read_text().splitlines(), start=1):
        try:
            rec = json.loads(line)
            out.append({"prompt": rec["prompt"], "completion": rec["completion"]})
        except (json.JSONDecodeError, KeyError, TypeError):
            raise TeriyakiError(f"{path}:{i}: not a prompt/completion record") from None
        if n is not None and len(out) >= n:
            break
    return out


def _encode(tokenizer, pair: dict, limit: int, where: str) -> tuple[list[int], list[int]]:
    prompt = check_encodable(tokenizer, pair["prompt"], where)
    completion = check_encodable(tokenizer, pair["completion"], where) + [tokenizer.eos_token_id]
    ids = (prompt + completion)[:limit]
    return ids, ([-100] * len(prompt) + completion)[:limit]


def _batches(items: list, size: int, pad: int):
    for i in range(0, len(items), size):
        chunk = items[i:i + size]
        width = max(len(ids) for ids, _ in chunk)
        ids = torch.tensor([x + [pad] * (width - len(x)) for x, _ in chunk])
        labels = torch.tensor([y + [-100] * (width - len(y)) for _, y in chunk])
        mask = torch.tensor([[1] * len(x) + [0] * (width - len(x)) for x, _ in chunk])
        yield ids, labels, mask


@torch.no_grad()
def _loss(model, items: list, size: int, pad: int, device: str) -> float:
    model.eval()
    total, count = 0.0, 0
    for ids, labels, mask in _batches(items, size, pad):
        out = model(input_ids=ids.to(device), attention_mask=mask.to(device), labels=labels.to(device))
        total += float(out.loss) * len(ids)
        count += len(ids)
    return total / max(1, count)


def fine_tune(cfg: HFTrainConfig, progress: bool = True) -> dict:
    torch.manual_seed(cfg.seed)
    if cfg.threads:
        torch.set_num_threads(cfg.threads)
    t0 = time.perf_counter()
    model, tokenizer = load_hf(cfg.base_model)
    if tokenizer.eos_token_id is None:
        raise TeriyakiError(f"{cfg.base_model}: the tokenizer has no end-of-text token")
    pad = tokenizer.pad_token_id if tokenizer.pad_token_id is not None else tokenizer.eos_token_id
    limit = int(getattr(model.config, "n_positions", None) or getattr(model.config, "max_position_embeddings", 1024))
    train = [_encode(tokenizer, p, limit, f"{d}/train.jsonl") for d in cfg.data for p in _pairs(d, "train", cfg.n)]
    val = [_encode(tokenizer, p, limit, f"{d}/validation.jsonl") for d in cfg.data
           for p in _pairs(d, "validation", 64)] if all((d / "validation.jsonl").exists() for d in cfg.data) else []
    if cfg.lora:
        try:
            from peft import LoraConfig, get_peft_model  # noqa: PLC0415 (optional)
        except ImportError:
            raise TeriyakiError("--lora needs peft: pip install -e '.[hf]'") from None
        model = get_peft_model(model, LoraConfig(r=cfg.lora_rank, lora_alpha=2 * cfg.lora_rank, task_type="CAUSAL_LM"))
    device = cfg.device or ("cuda" if torch.cuda.is_available() else "cpu")
    model.to(device)
    before = _loss(model, val, cfg.batch_size, pad, device) if val else None
    optimizer = torch.optim.AdamW([p for p in model.parameters() if p.requires_grad], lr=cfg.lr)
    rng = random.Random(cfg.seed)
    epoch_losses: list[float] = []
    steps_total = max(1, int(cfg.epochs * len(train) / cfg.batch_size + 0.999))
    step = 0
    while step < steps_total:
        model.train()
        order = train[:]
        rng.shuffle(order)
        losses = []
        for ids, labels, mask in _batches(order, cfg.batch_size, pad):
            out = model(input_ids=ids.to(device), attention_mask=mask.to(device),
                        labels=labels.to(device))
            optimizer.zero_grad()
            out.loss.backward()
            optimizer.step()
            losses.append(float(out.loss.detach()))
            step += 1
            if step >= steps_total:
                break
        epoch_losses.append(sum(losses) / len(losses))
        if progress:
            print(f"hf fine-tune: epoch {len(epoch_losses)} loss {epoch_losses[-1]:.4f}", flush=True)
    after = _loss(model, val, cfg.batch_size, pad, device) if val else None
    if cfg.lora:
        model = model.merge_and_unload()
    tmp = cfg.out.with_name(cfg.out.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    model.to("cpu").save_pretrained(tmp)
    tokenizer.save_pretrained(tmp)
    metrics = {"config": {k: str(v) if isinstance(v, Path) else v for k, v in asdict(cfg).items()
                          if k != "data"} | {"data": [str(d) for d in cfg.data]},
               "pairs": len(train), "steps": step, "epoch_loss": epoch_losses, "validation_loss_before": before,
               "validation_loss_after": after, "seconds": round(time.perf_counter() - t0, 1)}
    (tmp / "teriyaki_metrics.json").write_text(json.dumps(metrics, indent=1) + "\n")
    if cfg.out.exists():
        shutil.rmtree(cfg.out)
    tmp.rename(cfg.out)
    return metrics
