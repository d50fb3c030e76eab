"""Hostile input and faults: each case runs the real command (docs/robustness.md)."""
