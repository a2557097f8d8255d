"""Experiment scripts: each writes a results table that the README quotes."""
