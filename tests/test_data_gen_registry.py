"""data_gen.registry: every environment of the study is registered; unknown names list the valid ones."""

import pytest
from conftest import ARTICULATED

from data_gen import ENVS, make_env


STUDY_ENVS = {"pointmass", "pointmass_gravity", "reacher2", "reacher3", "double_reacher",
              "fetch", "panda", "panda_planar2", "panda_base3", "panda_base45",
              "panda_base_elbow"}


def test_every_study_env_is_registered():
    assert STUDY_ENVS <= set(ENVS)
    assert set(ARTICULATED) == STUDY_ENVS - {"pointmass", "pointmass_gravity", "fetch"}


def test_unknown_env_lists_valid_names():
    with pytest.raises(ValueError, match="pointmass"):
        make_env("no-such-robot")
    assert "pointmass" in ENVS
