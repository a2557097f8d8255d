"""eval.protocol: the frozen split of development and report seeds and their control
streams, and the refusal of a seed on the wrong side of it."""

import pytest

from eval.protocol import PROTOCOL, checked_seeds, split, split_of_run
from nvae.errors import UserError


def test_the_splits_share_no_seed_and_no_control_stream():
    dev, report = split("development"), split("report")
    assert dev.seeds == (0, 1, 2) and not set(dev.seeds) & set(report.seeds)
    assert dev.control_seed == 0 != report.control_seed  # seed 0: the training-time ControlLogger's


def test_a_seed_runs_only_in_its_own_split():
    dev, report = split("development"), split("report")
    assert checked_seeds(report, None) == report.seeds and checked_seeds(dev, [3, 4, 3]) == (3, 4)
    with pytest.raises(UserError, match="is a report seed: use --split report"):
        checked_seeds(dev, [0, report.seeds[0]])
    with pytest.raises(UserError, match="is not a report seed"):
        checked_seeds(report, [0])


def test_a_protocol_whose_splits_overlap_is_refused(tmp_path):
    path = tmp_path / "protocol.yaml"
    path.write_text(PROTOCOL.read_text().replace("seeds: [10, 11, 12]", "seeds: [2, 11, 12]"))
    with pytest.raises(UserError, match="share no seed"):
        split("report", path)
    with pytest.raises(UserError, match="unknown split 'test'"):
        split("test")


def test_a_run_is_a_report_run_only_on_a_report_seed_and_the_report_pairs():
    dev, report = split("development"), split("report")
    assert split_of_run(report.seeds[0], report.control_seed) == "report"
    assert split_of_run(dev.seeds[0], dev.control_seed) == "development"
    assert split_of_run(report.seeds[0], dev.control_seed) == "other"
    assert split_of_run(5, report.control_seed) == "other"
