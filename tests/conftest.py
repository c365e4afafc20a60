"""Test-wide settings: offline hub, headless MuJoCo."""

import os

import pytest

os.environ["HF_HUB_OFFLINE"] = "1"
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("WANDB_MODE", "disabled")


@pytest.fixture(scope="session")
def sim_dataset(tmp_path_factory):
    """A small recorded dataset and its spline conversion (tests/sim_dataset.py), once per session."""
    from tests.sim_dataset import record_sim_dataset

    return record_sim_dataset(tmp_path_factory.mktemp("sim_dataset"))
