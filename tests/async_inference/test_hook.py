"""The LeRobot 0.6.1 ``RobotClient`` methods lerobot_ff wraps, pinned; the robot's refusal of client
settings that break its reference; chunks that must not reach the robot, refused by the real client."""

from __future__ import annotations

import dataclasses
import inspect
import logging
import re

import numpy as np
import pytest
import torch

from lerobot_ff import compat, rendezvous
from lerobot_ff.async_inference import hook
from lerobot_ff.robots.ur_ff import UrFfConfig
from lerobot_ff.robots.ur_ff.async_settings import (
    RECOMMENDED_AGGREGATE,
    AsyncClientSettingsError,
    check_async_client,
)
from tests.helpers.async_inference import robot_client_module
from tests.helpers.tiny_act import make_tiny_act_checkpoint

FPS = 15


@pytest.fixture(scope="module")
def client_module(tmp_path_factory):
    return robot_client_module(tmp_path_factory.mktemp("robot_client"))


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    """A policy folder the robot's guard can read (no provenance: not refused); no server loads it."""
    return make_tiny_act_checkpoint(tmp_path_factory.mktemp("act"), {"front": (64, 48)}, np.zeros(6))


def client_config(checkpoint, mode="finite_difference", fps=FPS, aggregate=None, **robot):
    from lerobot.async_inference.configs import RobotClientConfig

    return RobotClientConfig(
        policy_type="act",
        pretrained_name_or_path=str(checkpoint),
        robot=UrFfConfig(backend="mujoco", sim_seed=0, reference_mode=mode, action_fps=FPS, **robot),
        actions_per_chunk=10,
        server_address="127.0.0.1:1",  # nothing is called in these tests
        fps=fps,
        aggregate_fn_name=aggregate or RECOMMENDED_AGGREGATE[mode],
    )


def test_the_wrapped_client_methods_have_the_pinned_signatures(client_module):
    for name, parameters in hook.WRAPPED_SIGNATURES.items():
        method = getattr(client_module.RobotClient, name)
        assert hasattr(method, hook.HOOK_MARK), f"RobotClient.{name} is not wrapped"
        assert tuple(inspect.signature(hook.stock_of(method)).parameters) == parameters


def test_the_client_config_fields_the_hook_reads_exist():
    from lerobot.async_inference.configs import AGGREGATE_FUNCTIONS, RobotClientConfig

    fields = {field.name for field in dataclasses.fields(RobotClientConfig)}
    assert {"robot", "fps", "aggregate_fn_name", "server_address"} <= fields
    assert set(AGGREGATE_FUNCTIONS) >= set(RECOMMENDED_AGGREGATE.values())


def test_another_lerobot_is_left_untouched(monkeypatch):
    monkeypatch.setattr(compat, "installed_lerobot_version", lambda: "0.7.0")

    class Client:
        def __init__(self, config): ...

    stock = Client.__init__
    assert hook.install_on(Client) is False
    assert Client.__init__ is stock


@pytest.mark.parametrize("mode", ["position", "finite_difference", "spline"])
def test_a_client_rate_other_than_action_fps_is_refused(mode):
    with pytest.raises(AsyncClientSettingsError, match=r"--fps=30 .* --robot.action_fps=15"):
        check_async_client(
            UrFfConfig(backend="mujoco", reference_mode=mode, action_fps=15), 30, "latest_only"
        )


def test_stream_mode_is_refused():
    with pytest.raises(AsyncClientSettingsError, match="stream"):
        check_async_client(UrFfConfig(backend="mujoco", reference_mode="stream"), 30, "latest_only")


@pytest.mark.parametrize("mode", sorted(RECOMMENDED_AGGREGATE))
def test_an_aggregate_function_other_than_the_recommended_one_warns(mode, caplog):
    config = UrFfConfig(backend="mujoco", reference_mode=mode, action_fps=FPS)
    with caplog.at_level(logging.WARNING):
        check_async_client(config, FPS, RECOMMENDED_AGGREGATE[mode])
    assert not caplog.records
    other = next(name for name in ("latest_only", "average") if name != RECOMMENDED_AGGREGATE[mode])
    with caplog.at_level(logging.WARNING):
        check_async_client(config, FPS, other)
    assert f"--aggregate_fn_name={RECOMMENDED_AGGREGATE[mode]}" in caplog.text


def test_the_client_refuses_before_the_robot_connects(client_module, checkpoint):
    with pytest.raises(AsyncClientSettingsError):
        client_module.RobotClient(client_config(checkpoint, fps=30))
    assert not list(rendezvous.robots())


@pytest.fixture
def client(client_module, checkpoint):
    client = client_module.RobotClient(client_config(checkpoint))
    yield client
    client.stop()


def chunk(client_module, actions):
    from lerobot.async_inference.helpers import TimedAction

    return [TimedAction(timestamp=0.0, timestep=i, action=torch.as_tensor(a)) for i, a in enumerate(actions)]


def test_a_valid_chunk_is_queued(client_module, client):
    actions = np.tile(np.r_[0.4, 0.1, 0.3, np.pi, 0.0, 0.0, 0.0], (3, 1))
    client._aggregate_action_queues(chunk(client_module, actions), client.config.aggregate_fn)
    assert client.action_queue.qsize() == 3
    assert client.running


@pytest.mark.parametrize(
    ("actions", "cause"),
    [
        (np.zeros((3, 6)), r"shape \(6,\), the robot takes \(7,\)"),
        (np.zeros((3, 8)), r"shape \(8,\), the robot takes \(7,\)"),
        (np.r_[[[0.4, 0.1, 0.3, np.pi, 0, 0, 0]] * 2, [[0.4, np.nan, 0.3, np.pi, 0, 0, 0]]], "not finite"),
        (np.r_[[[0.4, 0.1, np.inf, np.pi, 0, 0, 0]]], "not finite"),
    ],
)
def test_a_malformed_chunk_is_refused_whole_and_stops_the_client(client_module, client, actions, cause):
    client._aggregate_action_queues(chunk(client_module, actions), client.config.aggregate_fn)
    assert client.action_queue.qsize() == 0  # nothing of it can reach the robot
    assert not client.running
    assert "refused an action chunk" in getattr(client, hook.STOP_CAUSE)
    assert re.search(cause, getattr(client, hook.STOP_CAUSE))
