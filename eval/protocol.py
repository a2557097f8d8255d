"""The held-out protocol: development seeds, on which settings are chosen, and report seeds, frozen
in ``configs/protocol/splits.yaml``, on which nothing is chosen and from which the headline
numbers come.

Each split also names the seed of the start/goal pairs of the control evaluated after fit
(``train.py --eval_seed``); the report split's is a stream that neither the development runs nor
the training-time control check draw from. A report seed runs only in the report split, and the
report split runs only report seeds, so a number measured on a report seed cannot have been
produced by a development run.
"""

from dataclasses import dataclass
from pathlib import Path

import yaml

from nvae.errors import UserError

PROTOCOL = Path(__file__).resolve().parents[1] / "configs" / "protocol" / "splits.yaml"
SPLITS = ("development", "report")


@dataclass(frozen=True)
class Split:
    """One split of the protocol: its name, its seeds and the seed of its evaluation pairs."""

    name: str
    seeds: tuple[int, ...]
    control_seed: int


def split(name: str, path: Path = PROTOCOL) -> Split:
    """The split ``name`` (``"development"`` or ``"report"``) of the protocol file.

    Raises:
        UserError: an unknown split, or a protocol file whose splits share a seed or a control
            seed.
    """
    if name not in SPLITS:
        raise UserError(f"unknown split {name!r}; valid: {', '.join(SPLITS)}")
    protocol = yaml.safe_load(path.read_text())
    splits = {key: Split(key, tuple(int(s) for s in protocol[key]["seeds"]), int(protocol[key]["control_seed"]))
              for key in SPLITS}
    dev, report = splits["development"], splits["report"]
    if set(dev.seeds) & set(report.seeds) or dev.control_seed == report.control_seed:
        raise UserError(f"{path}: the development and report splits must share no seed and no control seed")
    return splits[name]


def checked_seeds(chosen: Split, seeds: list[int] | None) -> tuple[int, ...]:
    """The seeds to run in split ``chosen``: its own where ``seeds`` is None, else ``seeds``,
    which in the report split must be report seeds and in the development split must not be.

    Raises:
        UserError: a seed on the wrong side of the split.
    """
    if seeds is None:
        return chosen.seeds
    report = split("report").seeds
    wrong = [s for s in seeds if (s in report) != (chosen.name == "report")]
    if wrong:
        where = "is not a report seed" if chosen.name == "report" else "is a report seed: use --split report"
        raise UserError(f"seed {wrong[0]} {where} (report seeds {list(report)}, configs/protocol/splits.yaml)")
    return tuple(dict.fromkeys(seeds))


def split_of_run(seed: int | None, control_seed: int | None) -> str:
    """The split a trained run belongs to: ``"report"`` where both its training seed and the seed of
    its evaluation pairs (``--eval_seed``) are the report split's, ``"development"`` where both are
    the development split's, else ``"other"`` (a seed of neither, or seeds of both)."""
    for name in SPLITS:
        chosen = split(name)
        if seed in chosen.seeds and control_seed == chosen.control_seed:
            return name
    return "other"
