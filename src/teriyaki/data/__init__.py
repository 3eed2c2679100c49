"""Data sets of problem -> plan pairs: generate, solve, validate, split, write JSONL (resumable)."""
