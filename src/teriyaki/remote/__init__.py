"""Planners whose model runs elsewhere: any OpenAI-compatible completions server (the paper's setting)."""
