"""Registries of the quoted values of the lessons' prose (tests/prose/harness.py says how)."""
