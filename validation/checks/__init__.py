"""Checks that run a compiled controller against a reference (here: processor in the loop)."""
