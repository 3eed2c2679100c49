"""A Hugging Face backend: fine-tune any local causal language model on the paper's JSONL and plan with
it in the paper's open-loop format (`pip install -e ".[hf]"`; no weights are ever downloaded).

`train.py` fine-tunes (full, or LoRA through `peft`); `planner.py` streams plans with the model's own
tokenizer, masked (`decoding.ActionMask`, a `LogitsProcessor`: only token sequences that continue an
action the engine says is applicable) or free (the paper's setting, checked at the end of each line).
"""
