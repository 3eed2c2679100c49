"""Bridges to other planning toolkits (unified-planning)."""
