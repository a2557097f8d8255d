"""Benchmarks whose tables the README quotes; each writes JSON and Markdown under results/."""
