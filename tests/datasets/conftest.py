"""Fixtures of tests/datasets."""

import pytest

from tests.helpers.pose_datasets import build_dataset


@pytest.fixture
def make_dataset(tmp_path):
    """Factory: ``make_dataset(name, episodes, action_names=...) -> root`` under tmp_path."""

    def make(name, episodes, **kwargs):
        return build_dataset(tmp_path / name, episodes, **kwargs)

    return make
