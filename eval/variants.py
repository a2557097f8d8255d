"""The named variants of the project's comparisons, read from one file, ``configs/study/variants.yaml``:
blocks that map a variant's name to its ``train.py fit`` arguments (a list of strings), which the
study (``experiments.study.plan``), its runner on one environment (``experiments.seeds``) and the
training-step benchmark (``benchmarks.step_variants``) all read. In the study's named blocks a
variant may instead be the name of the claim variant whose runs it shares.
"""

from pathlib import Path

import yaml

VARIANTS_FILE = Path(__file__).resolve().parents[1] / "configs" / "study" / "variants.yaml"

Variant = list[str] | str  # `train.py fit` arguments, or the claim variant whose runs a named variant shares


def read_variants_file(path: Path = VARIANTS_FILE) -> dict:
    """The whole file, as YAML reads it."""
    return yaml.safe_load(path.read_text())


def checked_block(block: dict | None, where: str, path: Path = VARIANTS_FILE,
                  shared: bool = False) -> dict[str, Variant]:
    """``block`` (``{}`` for None), once every variant in it is a list of strings, or, with
    ``shared``, the name of another variant.

    Raises:
        ValueError: a variant that is neither (an unquoted number or boolean among its arguments).
    """
    for name, arguments in (block or {}).items():
        valid = (shared and isinstance(arguments, str)) or (
            isinstance(arguments, list) and all(isinstance(a, str) for a in arguments))
        if not valid:
            raise ValueError(f"{path}: {where} {name!r} is {arguments!r}, not a list of strings"
                             + (" or a claim variant's name" if shared else ""))
    return dict(block or {})


def variant_block(*keys: str, path: Path = VARIANTS_FILE) -> dict[str, list[str]]:
    """The block of ``path`` under ``keys`` (``"seeds", "pointmass"`` for instance), checked;
    ``{}`` where the file has no such block."""
    block = read_variants_file(path)
    for key in keys:
        block = (block or {}).get(key)
    return checked_block(block, ": ".join(keys) + ":", path)
