"""README.md, docs/results.md and docs/limitations.md quote no measured number by hand: the
README's headline table is the one ``python -m experiments.study --report`` writes from
results/study/results.json, its sample output of ``python train.py`` has the numbers of the log of
the run it names, and outside those two blocks no file holds a percentage, a decimal number or a duration other than the settings
listed in :data:`SETTINGS`, each with its reason."""

import json
import re
from pathlib import Path

from experiments import study

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
CHECKED = (README, ROOT / "docs" / "results.md", ROOT / "docs" / "limitations.md")  # they quote no measurement by hand

SAMPLE_BEGIN, SAMPLE_END = "<!-- sample-output:begin -->", "<!-- sample-output:end -->"
SAMPLE_LOG = ROOT / "results" / "pointmass_seeds" / "default-seed2.log"  # the run the sample output is of
SUMMARY_LABELS = ("decoder refit ", "transition refit ", "run directory", "TensorBoard", "checkpoints", "last ",
                  "figures, metrics", "training images", "latent map ", "P control",
                  "action axes ")  # the lines of train.py's printed summary
NUMBER = re.compile(r"(?<![\w.])-?\d[\d,]*(?:\.\d+)?%?")  # 176,000 or -0.029 or 100%, not the 2 of R2

MEASURED = re.compile(  # what a measurement looks like in prose
    r"(?<![\w.])\d+(?:[.,]\d+)*\s*%"  # a percentage
    r"|(?<![\w.])\d+\.\d+"  # a decimal number
    r"|(?<![\w.])\d+(?:\s*[-–]\s*\d+)?\s*(?:min|minutes?|s|seconds?|h|hours?)\b")  # a duration

SETTINGS = {  # phrases of the checked files whose numbers are settings or versions, not results
    "Python ≥ 3.10": "the Python version the project requires",
    "torch==2.13.0": "the pinned torch version",
    "3-5 minutes on 2 CPU cores": "a planning time in the Quick start block (3 with bf16, 5 in fp32: "
                                  "docs/performance.md), which stays verbatim (.ci/run runs its command 2)",
    "about 5 minutes on 2 CPU cores": "the same, for the test command",
    "0.6 m square": "the point mass's workspace (data_gen/pointmass.py)",
    "Δt = 0.5 s": "the point mass's step (configs/envs/pointmass.yaml)",
    "Kd = 0.5": "the paper's derivative gain, eval.control's default",
    "2.5%, 5% and 10% of the box's largest side": "the success tolerances every run records",
}


def between(text: str, begin: str, end: str) -> str:
    """What lies between the one ``begin`` and the one ``end`` of ``text``."""
    assert text.count(begin) == 1 and text.count(end) == 1, (begin, end)
    return text.split(begin)[1].split(end)[0]


def test_readme_headline_is_the_generated_table():
    summary = json.loads((study.README_RESULTS / study.RESULTS_JSON).read_text())
    remedy = "run python -m experiments.study --report"
    assert (study.README_RESULTS / study.HEADLINE_MD).read_text() == study.headline(summary), remedy
    assert study.embedded_block(README.read_text()) == study.readme_block(), remedy


def test_sample_output_has_the_numbers_of_its_runs_log():
    """Line by line, the README's sample output has the label and the numbers that the run it
    names printed (its paths are the default run directory's, not the seed runner's)."""
    shown = between(README.read_text(), SAMPLE_BEGIN, SAMPLE_END).strip().removeprefix("```").removesuffix("```")
    shown = shown.strip("\n").splitlines()
    printed = [s for s in re.split(r"[\r\n]", SAMPLE_LOG.read_text()) if s.strip().startswith(SUMMARY_LABELS)]
    assert len(shown) == len(printed) == len(SUMMARY_LABELS)
    for ours, logged in zip(shown, printed):
        assert ours.split()[0] == logged.split()[0], (ours, logged)
        assert NUMBER.findall(ours) == NUMBER.findall(logged), (ours, logged)


def hand_typed(text: str) -> list[tuple[int, str]]:
    """``(line, measurement)`` of each number in ``text`` that looks measured, outside its
    generated headline block, its sample output and the :data:`SETTINGS` phrases."""
    for begin, end in ((study.HEADLINE_BEGIN, study.HEADLINE_END), (SAMPLE_BEGIN, SAMPLE_END)):
        if begin in text:
            inside = between(text, begin, end)
            text = text.replace(inside, "\n" * inside.count("\n"))  # keeps the line numbers
    for phrase in SETTINGS:
        text = text.replace(phrase, " " * len(phrase))
    return [(text.count("\n", 0, m.start()) + 1, m.group()) for m in MEASURED.finditer(text)]


def test_no_measured_number_is_typed_by_hand():
    found = {path.name: hand_typed(path.read_text()) for path in CHECKED}
    assert found == {path.name: [] for path in CHECKED}, (
        "link the generated table that holds these numbers instead, or, for a setting, add it to SETTINGS")


def test_every_setting_phrase_is_still_quoted():
    texts = [path.read_text() for path in CHECKED]
    assert [phrase for phrase in SETTINGS if not any(phrase in text for text in texts)] == []


def test_the_check_finds_measurements():
    text = "P 98% of 50 pairs, worst |r| 0.994-0.999, 2.6-2.7 min a run, about 10 s, 3 minutes; seeds 0-2, 500 steps"
    assert [found for _, found in hand_typed(text)] == ["98%", "0.994", "0.999", "2.6", "2.7", "10 s", "3 minutes"]
