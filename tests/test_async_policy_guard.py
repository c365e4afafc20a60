"""``ur_ff``'s policy guard under LeRobot's async inference: the robot runs beside ``robot_client``, the
checkpoint lives on the policy server's machine.

The client process parses a ``RobotClientConfig`` and builds the robot from its ``robot`` field
(``RobotClient.__init__``: ``make_robot_from_config(config.robot)``, then ``connect()``); so do these
tests, in-process, with a real ``ur_ff`` on MuJoCo (lock-step). The config names the policy
(``pretrained_name_or_path``): the guard reads its provenance from that folder or hub repo id where
this machine can, or from ``--robot.policy_provenance``, and refuses otherwise, saying how to pass it.
"""

import gc
import logging
import shutil

import pytest
from lerobot.async_inference.configs import RobotClientConfig
from lerobot.robots import make_robot_from_config

import lerobot_ff.sim.driver  # noqa: F401  its first import keeps the importing frames (a test's config) alive
from lerobot_ff import rendezvous
from lerobot_ff.contracts import CHECKPOINT_PROVENANCE_FILE, POLICY_PREPROCESSOR_FILE
from lerobot_ff.robots.ur_ff import UrFfConfig
from lerobot_ff.robots.ur_ff import policy_guard as guard_module
from lerobot_ff.robots.ur_ff.policy_guard import OPT_IN, PROVENANCE_OPTION, PolicyMismatchError
from tests.helpers.checkpoints import FPS, hub_cache_with, recorded_sidecar, trained_checkpoint
from tests.helpers.robots import pose_action, pose_of
from tests.helpers.tiny_pi05 import use_hub_cache

ON_THE_SERVER = "/srv/gpu-box/outputs/train/act/checkpoints/last/pretrained_model"  # not on this machine


@pytest.fixture(autouse=True)
def no_policy_loaded():
    """No policy before a test, and none after it: a client config that outlived its test would make
    every later ``ur_ff`` of the session check its policy at connect."""
    gc.collect()
    assert rendezvous.policy() is None
    yield
    gc.collect()
    assert rendezvous.policy() is None


@pytest.fixture(scope="module")
def checkpoints(tmp_path_factory):
    """Two policies trained on recordings in finite-difference and in position mode."""
    folder = tmp_path_factory.mktemp("checkpoints")
    return {
        mode: trained_checkpoint(folder, mode, recorded_sidecar(mode))
        for mode in ("finite_difference", "position")
    }


def client_config(source, tmp_path, mode: str, **robot) -> RobotClientConfig:
    """What ``robot_client --robot.type=ur_ff --pretrained_name_or_path=<source> ...`` parses."""
    return RobotClientConfig(
        policy_type="act",
        pretrained_name_or_path=str(source),
        robot=UrFfConfig(
            backend="mujoco",
            sim_seed=0,
            reference_mode=mode,
            action_fps=FPS,
            calibration_dir=tmp_path / "calibration",
            **robot,
        ),
        actions_per_chunk=10,
    )


def first_action(config: RobotClientConfig) -> float:
    """Build and connect the robot as the client does and send it one action (a hold); returns how
    far (s) the simulation stepped. Raises what ``send_action`` raises."""
    robot = make_robot_from_config(config.robot)
    robot.connect()
    try:
        t = robot.now()
        try:
            robot.send_action(pose_action(pose_of(robot.get_observation()), 0.0))
        finally:
            stepped = robot.now() - t
        return stepped
    finally:
        robot.disconnect()


def test_a_remote_policy_whose_checkpoint_is_not_here_is_refused_saying_how_to_pass_it(tmp_path):
    config = client_config(ON_THE_SERVER, tmp_path, "finite_difference")
    assert rendezvous.policy().remote and rendezvous.policy().source == ON_THE_SERVER
    robot = make_robot_from_config(config.robot)
    with pytest.raises(PolicyMismatchError) as refusal:
        robot.connect()  # the client names the policy first: refused before the robot starts
    assert not robot.is_connected
    message = str(refusal.value)
    assert ON_THE_SERVER in message and "on the policy server" in message
    assert f"{PROVENANCE_OPTION}=" in message and CHECKPOINT_PROVENANCE_FILE in message and OPT_IN in message


def test_a_remote_policy_is_checked_through_the_folder_the_client_names(tmp_path, checkpoints):
    """Server and client on one machine: the client's path is a folder here."""
    config = client_config(checkpoints["finite_difference"], tmp_path, "position")
    with pytest.raises(PolicyMismatchError, match="position-only"):
        first_action(config)
    config = client_config(checkpoints["finite_difference"], tmp_path, "finite_difference")
    assert first_action(config) > 0


def test_a_remote_policy_is_checked_through_its_hub_repo_id_in_the_hub_cache(tmp_path, checkpoints):
    model = checkpoints["finite_difference"]
    cache = hub_cache_with(
        tmp_path, "user/fd_policy", model, (CHECKPOINT_PROVENANCE_FILE, POLICY_PREPROCESSOR_FILE)
    )
    with use_hub_cache(cache):  # HF_HUB_OFFLINE (tests/conftest.py): the cache alone
        matched = client_config("user/fd_policy", tmp_path, "finite_difference")
    assert first_action(matched) > 0
    del matched
    with use_hub_cache(cache):
        refused = client_config("user/fd_policy", tmp_path, "position")
    with pytest.raises(PolicyMismatchError, match="position-only"):
        first_action(refused)


def test_policy_provenance_names_what_the_server_runs(tmp_path, checkpoints):
    """The checkpoint's lerobot_ff.json copied to the robot's machine (or its folder, or repo id)."""
    here = tmp_path / "copied"
    here.mkdir()
    for mode, model in checkpoints.items():
        shutil.copy(model / CHECKPOINT_PROVENANCE_FILE, here / f"{mode}.json")
    config = client_config(ON_THE_SERVER, tmp_path, "position", policy_provenance=str(here / "position.json"))
    assert first_action(config) > 0
    config = client_config(
        ON_THE_SERVER, tmp_path, "position", policy_provenance=str(here / "finite_difference.json")
    )
    with pytest.raises(PolicyMismatchError, match="position-only"):
        first_action(config)
    config = client_config(ON_THE_SERVER, tmp_path, "position", policy_provenance=str(here / "missing.json"))
    with pytest.raises(PolicyMismatchError, match="policy_provenance='.*missing.json'"):
        first_action(config)


def test_the_ablation_flag_runs_a_remote_policy_it_cannot_check_with_a_warning(tmp_path, caplog):
    config = client_config(ON_THE_SERVER, tmp_path, "finite_difference", allow_mismatched_policy=True)
    with caplog.at_level(logging.WARNING, logger=guard_module.__name__):
        assert first_action(config) > 0
    (warning,) = [r.getMessage() for r in caplog.records if r.name == guard_module.__name__]
    assert "provenance is unreadable (allow_mismatched_policy)" in warning and ON_THE_SERVER in warning


def test_the_ablation_flag_runs_a_mismatched_remote_policy_with_a_warning(tmp_path, checkpoints, caplog):
    config = client_config(
        checkpoints["finite_difference"], tmp_path, "position", allow_mismatched_policy=True
    )
    with caplog.at_level(logging.WARNING, logger=guard_module.__name__):
        assert first_action(config) > 0
    (warning,) = [r.getMessage() for r in caplog.records if r.name == guard_module.__name__]
    assert "running a mismatched policy (allow_mismatched_policy)" in warning and "position-only" in warning
