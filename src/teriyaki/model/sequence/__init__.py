"""The sequence model family: a small GPT over PDDL tokens, state-fed (`planner.py`, one prompt per step with
the engine's state) or open-loop (`open_loop.py`, the paper's setting), its tokenizer and encodings, numpy and
torch forward passes, checkpoints and training."""
