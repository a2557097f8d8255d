"""The README's Python API snippet, run as written on the tiny trained checkpoint: load, encode,
decode, and P/PI control from pixels of its own environment."""

import re
from pathlib import Path

import numpy as np

README = Path(__file__).resolve().parents[1] / "README.md"
CHECKPOINT = "runs/nvae/version_0/checkpoints/last.ckpt"


def api_snippet(text: str) -> str:
    """The first ``python`` code block after the heading ``## Python API``."""
    section = text.split("\n## Python API\n", 1)[1]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_the_readme_api_snippet_runs_on_a_trained_checkpoint(tiny_checkpoint, capsys):
    snippet = api_snippet(README.read_text())
    assert CHECKPOINT in snippet
    namespace: dict = {}
    exec(compile(snippet.replace(CHECKPOINT, str(tiny_checkpoint)), "README.md", "exec"), namespace)
    model, run, images = namespace["model"], namespace["run"], namespace["images"]
    assert run["latents"].shape == (101, model.latent_dim) and run["actions"].shape == (100, 2)
    assert images.dtype == np.uint8 and images.shape == (200, model.image_size, model.image_size, 3)
    assert np.all(np.abs(run["actions"]) <= 1.0)
    assert f"(101, {model.latent_dim}) (100, 2)" in capsys.readouterr().out
