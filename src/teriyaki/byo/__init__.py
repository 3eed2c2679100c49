"""Bring your own domain: the whole pipeline from a domain file and an example task (`pipeline.py`)."""
