"""`python -m benchmarks` (benchmarks/__main__.py): every part writes under one resolved --out,
whatever the working directory, and the tables are joined there."""

import json
from pathlib import Path

import benchmarks.__main__ as run_all
from benchmarks import control, generation, step_variants, tessellation, training
from benchmarks.machine import write_results


def test_a_relative_out_is_resolved_once_for_every_part_and_the_join(tmp_path, monkeypatch, capsys):
    """From another working directory, ``--out results`` is that directory's results/: each part
    named is given it as an absolute path and writes its JSON there, the joined README holds the
    parts' tables, and every path printed is absolute."""
    given = {}

    def fake_part(name: str):
        def main(argv: list[str]) -> None:
            given[name] = argv
            write_results(Path(argv[argv.index("--out") + 1]), name, {"part": name}, [f"| {name} table |"])
        return main

    for module in (control, generation, step_variants, tessellation, training):
        monkeypatch.setattr(module, "main", fake_part(module.__name__.split(".")[-1]))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    run_all.main(["--out", "results", "--parts", "generation", "training", "--generation-episodes", "3"])
    out = (elsewhere / "results").resolve()
    assert given == {"generation": ["--episodes", "3", "--out", str(out)], "training": ["--out", str(out)]}
    assert json.loads((out / "training.json").read_text()) == {"part": "training"}
    readme = (out / "README.md").read_text()
    assert "## Dataset generation, frames/s\n\n| generation table |" in readme
    assert "## Training, images/s\n\n| training table |" in readme and "## Render settings" not in readme
    printed = capsys.readouterr().out.splitlines()
    assert f"wrote {out / 'training.json'} and {out / 'training.md'}" in printed
    assert printed[-1] == f"wrote {out / 'README.md'}"
