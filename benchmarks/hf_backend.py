"""Throughput of the Hugging Face backend on this CPU: decoding tokens/s and time to the first action,
masked and free, for a GPT-2-sized config (124 M parameters) and a ~10 M one. Random weights (nothing is
downloaded; speed does not depend on what the weights say), a byte-level BPE tokenizer trained on the
paper's prompts. Masked decoding with random weights runs until max_tokens or no action is left, so it
measures the mask's cost at full length.

    python benchmarks/hf_backend.py [--problems 5] [--max-tokens 200] [--threads 2]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from test_hf_backend import tiny_model  # noqa: E402

from teriyaki.data.formats import paper_prompt  # noqa: E402
from teriyaki.domains import resolve_domain  # noqa: E402
from teriyaki.model.hf.planner import HFPlanner  # noqa: E402
from teriyaki.pddl import Task  # noqa: E402

REFERENCE = Path(os.environ.get("TERIYAKI_REFERENCE", ROOT.parent / "shared" / "reference"))
CONFIGS = {"GPT-2 small shape (12 x 768)": {"n_layer": 12, "n_embd": 768},
           "~10 M (8 x 320)": {"n_layer": 8, "n_embd": 320}}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--problems", type=int, default=5)
    ap.add_argument("--max-tokens", type=int, default=200)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    domain = resolve_domain("joint_bar_macro")
    files = sorted((REFERENCE / "test" / "problems").glob("*.pddl"))
    tasks = [Task.from_files(domain, f) for f in files[: args.problems]]
    texts = [paper_prompt(Task.from_files(domain, f)) for f in files[100:300]]
    report = {}
    for name, cfg in CONFIGS.items():
        folder = tiny_model(Path(tempfile.mkdtemp()), texts, **cfg)
        for mask in (True, False):
            planner = HFPlanner.load(folder, mask=mask, fallback=None, max_tokens=args.max_tokens)
            params = sum(p.numel() for p in planner.model.parameters())
            rates, firsts = [], []
            for task in tasks:
                t0 = time.perf_counter()
                stream = planner.plan(task)
                n_tokens = 0
                counter = planner.model.forward

                def counted(*a, _f=counter, **k):
                    nonlocal n_tokens
                    n_tokens += 1
                    return _f(*a, **k)

                planner.model.forward = counted
                first = None
                for _ in stream:
                    first = first if first is not None else time.perf_counter() - t0
                planner.model.forward = counter
                rates.append(n_tokens / (time.perf_counter() - t0))
                if first is not None:
                    firsts.append(first)
            key = f"{name} ({params / 1e6:.1f} M params), {'masked' if mask else 'free'}"
            report[key] = {"tokens_per_s": round(statistics.median(rates), 1),
                           "first_action_s": round(statistics.median(firsts), 3) if firsts else None}
            print(key, report[key], flush=True)
    print(json.dumps(report))


if __name__ == "__main__":
    main()
