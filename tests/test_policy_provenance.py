"""A checkpoint carries its dataset's provenance in ``pretrained_model/lerobot_ff.json``, loads in stock
LeRobot without the plugin, and ``ur_ff`` checks it before a loaded policy's first action: the real
training path (``save_checkpoint``, wrapped), the real load (``make_pre_post_processors(...,
pretrained_path=...)``, what lerobot-rollout, lerobot-record and lerobot-eval call) and a real
``ur_ff`` on MuJoCo (lock-step)."""

import dataclasses
import gc
import inspect
import json
import logging
import os
import shutil
import subprocess
import sys
import sysconfig

import pytest

from lerobot_ff import rendezvous
from lerobot_ff.contracts import (
    CHECKPOINT_PROVENANCE_FILE,
    POLICY_PREPROCESSOR_FILE,
    PolicyProvenanceUnavailable,
    read_policy_provenance,
    write_provenance_file,
)
from lerobot_ff.policy_provenance import (
    CLIENT_CONFIG_FIELDS,
    CLIENT_MARK,
    FROM_PRETRAINED_PARAMETERS,
    HOOK_MARK,
    LOAD_MARK,
    SAVE_CHECKPOINT_PARAMETERS,
    STEP_NAME,
    PolicyProvenanceStep,
    policy_provenance,
)
from lerobot_ff.robots.ur_ff import UrFf, UrFfConfig
from lerobot_ff.robots.ur_ff import policy_guard as guard_module
from lerobot_ff.robots.ur_ff.policy_guard import PolicyMismatchError
from lerobot_ff.robots.ur_ff.recording import recording_settings
from tests.helpers.checkpoints import FPS, hub_cache_with, recorded_sidecar, trained_checkpoint
from tests.helpers.robots import pose_action, pose_of, sim_robot


@pytest.fixture(autouse=True)
def no_policy_loaded():
    """Policies of earlier tests are gone (the rendezvous holds them weakly), so ``ur_ff`` checks this test's."""
    gc.collect()
    assert rendezvous.policy() is None


def load_processors(folder):
    """What lerobot-rollout does with ``--policy.path``."""
    from lerobot.configs.policies import PreTrainedConfig
    from lerobot.policies import make_pre_post_processors

    return make_pre_post_processors(PreTrainedConfig.from_pretrained(folder), pretrained_path=str(folder))


def legacy_checkpoint(folder, provenance: dict | None):
    """A checkpoint as lerobot-ff wrote them before lerobot_ff.json: the provenance step at the end of
    its preprocessor."""
    preprocessor, _ = load_processors(folder)
    preprocessor.steps = [*preprocessor.steps, PolicyProvenanceStep(provenance)]
    preprocessor.save_pretrained(folder)
    (folder / CHECKPOINT_PROVENANCE_FILE).unlink(missing_ok=True)


def make_robot(tmp_path, mode: str, **overrides) -> UrFf:
    return sim_robot(
        reference_mode=mode, action_fps=FPS, calibration_dir=tmp_path / "calibration", **overrides
    )


def hold_action(robot: UrFf) -> dict:
    return pose_action(pose_of(robot.get_observation()), 0.0)


# --- the checkpoint ---------------------------------------------------------------------------------


def test_training_writes_the_provenance_beside_the_configs_and_no_processor_step(tmp_path):
    model = trained_checkpoint(tmp_path, "policy", recorded_sidecar())
    expected = policy_provenance(tmp_path / "policy_dataset", "local/demos")
    assert json.loads((model / CHECKPOINT_PROVENANCE_FILE).read_text()) == expected
    assert (
        expected["recording"]["reference_mode"] == "finite_difference"
        and "episodes" not in expected["recording"]
    )
    steps = json.loads((model / POLICY_PREPROCESSOR_FILE).read_text())["steps"]
    assert STEP_NAME not in [step.get("registry_name") for step in steps]
    assert read_policy_provenance(model) == expected
    assert read_policy_provenance(model / CHECKPOINT_PROVENANCE_FILE) == expected


def test_training_on_a_dataset_without_a_sidecar_writes_no_provenance(tmp_path):
    model = trained_checkpoint(tmp_path, "foreign", None)
    assert not (model / CHECKPOINT_PROVENANCE_FILE).exists()
    assert read_policy_provenance(model) is None


def test_training_resumed_from_an_old_checkpoint_does_not_write_its_step_again(tmp_path):
    model = trained_checkpoint(tmp_path, "policy", recorded_sidecar(), legacy_step=True)
    steps = json.loads((model / POLICY_PREPROCESSOR_FILE).read_text())["steps"]
    assert STEP_NAME not in [step.get("registry_name") for step in steps]
    assert read_policy_provenance(model)["recording"]["reference_mode"] == "finite_difference"


# A process with LeRobot and nothing of lerobot-ff: `-I -S` (no PYTHONPATH, no current directory, no
# site processing, so no editable finder of the project's .pth), with site-packages alone on sys.path.
# It loads the policy and its processors as LeRobot's policy_server does, and infers one action; then
# the same with a checkpoint that has the old provenance step (one process: each costs a LeRobot start).
STOCK_LOAD = r"""
import importlib.util, json, sys
sys.path.append(sys.argv[1])
assert importlib.util.find_spec("lerobot_ff") is None and importlib.util.find_spec("lerobot_robot_ff") is None
import torch
from lerobot.configs.policies import PreTrainedConfig
from lerobot.policies import get_policy_class, make_pre_post_processors
def infer(model):
    policy = get_policy_class(PreTrainedConfig.from_pretrained(model).type).from_pretrained(model)
    preprocessor, postprocessor = make_pre_post_processors(
        policy.config,
        pretrained_path=model,
        preprocessor_overrides={
            "device_processor": {"device": "cpu"},
            "rename_observations_processor": {"rename_map": {}},
        },
        postprocessor_overrides={"device_processor": {"device": "cpu"}},
    )
    batch = {key: torch.zeros(feature.shape) for key, feature in policy.config.input_features.items()}
    with torch.no_grad():
        return postprocessor(policy.select_action(preprocessor(batch)))
action = infer(sys.argv[2])
try:  # a checkpoint with the old provenance step: refused here, where the plugin is absent
    infer(sys.argv[3])
    refused = None
except Exception as error:
    refused = str(error)
print(json.dumps({
    "action_shape": list(action.shape),
    "finite": bool(torch.isfinite(action).all()),
    "lerobot_ff_imported": any(name.split(".")[0] in ("lerobot_ff", "lerobot_robot_ff") for name in sys.modules),
    "legacy_refused": refused,
}))
"""


def load_in_stock_lerobot(model, legacy) -> subprocess.CompletedProcess:
    env = {"HF_HUB_OFFLINE": "1", "PATH": os.environ.get("PATH", ""), "HOME": os.environ.get("HOME", "/")}
    return subprocess.run(
        [
            sys.executable,
            "-I",
            "-S",
            "-c",
            STOCK_LOAD,
            sysconfig.get_paths()["purelib"],
            str(model),
            str(legacy),
        ],
        env=env,
        cwd=model,
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_a_fresh_checkpoint_loads_its_policy_and_processors_in_stock_lerobot_alone(tmp_path):
    model = trained_checkpoint(tmp_path, "policy", recorded_sidecar())
    legacy = tmp_path / "legacy_model"
    shutil.copytree(model, legacy)
    legacy_checkpoint(legacy, policy_provenance(tmp_path / "policy_dataset", "local/demos"))
    loaded = load_in_stock_lerobot(model, legacy)
    assert loaded.returncode == 0, loaded.stderr[-3000:]
    result = json.loads(loaded.stdout.strip().splitlines()[-1])
    # The same process refuses the checkpoint with the old step: the plugin is really absent there.
    refused = result.pop("legacy_refused")
    assert refused is not None and f"Processor step '{STEP_NAME}' not found in registry" in refused, refused
    assert result == {"action_shape": [1, 7], "finite": True, "lerobot_ff_imported": False}


def test_an_old_checkpoint_with_the_step_still_loads_with_the_plugin_and_is_read(tmp_path):
    model = trained_checkpoint(tmp_path, "policy", recorded_sidecar())
    provenance = read_policy_provenance(model)
    legacy_checkpoint(model, provenance)
    assert read_policy_provenance(model) == provenance  # read from the step
    preprocessor, _ = load_processors(model)
    (step,) = [step for step in preprocessor.steps if isinstance(step, PolicyProvenanceStep)]
    transition = {"observation": {"x": 1}}
    assert step(transition) is transition  # it changes nothing
    assert rendezvous.policy().provenance == provenance  # where ur_ff's guard finds it


def test_loading_a_preprocessor_joins_the_rendezvous_with_its_provenance(tmp_path):
    model = trained_checkpoint(tmp_path, "policy", recorded_sidecar())
    processors = load_processors(model)
    loaded = rendezvous.policy()
    assert loaded.source == str(model) and not loaded.remote and loaded.unavailable is None
    assert loaded.provenance == read_policy_provenance(model)
    del processors, loaded
    gc.collect()
    assert rendezvous.policy() is None  # the pipeline keeps it; dropped, it leaves


def test_the_provenance_of_a_hub_repo_id_is_read_from_the_hub_cache_offline(tmp_path):
    model = trained_checkpoint(tmp_path, "policy", recorded_sidecar())
    expected = read_policy_provenance(model)
    cache = hub_cache_with(
        tmp_path, "user/fd_policy", model, (CHECKPOINT_PROVENANCE_FILE, POLICY_PREPROCESSOR_FILE)
    )
    assert read_policy_provenance("user/fd_policy", cache_dir=cache) == expected
    # Offline, a cached repo without the file cannot tell whether the hub has it.
    cache = hub_cache_with(tmp_path / "partial", "user/fd_policy", model, (POLICY_PREPROCESSOR_FILE,))
    with pytest.raises(PolicyProvenanceUnavailable, match="not in the hub cache"):
        read_policy_provenance("user/fd_policy", cache_dir=cache)
    with pytest.raises(PolicyProvenanceUnavailable, match="not in the hub cache"):
        read_policy_provenance("user/elsewhere", cache_dir=cache)
    with pytest.raises(PolicyProvenanceUnavailable, match="nor a hub repo id"):
        read_policy_provenance("/on/the/server/pretrained_model")
    with pytest.raises(PolicyProvenanceUnavailable, match="not a LeRobot policy checkpoint folder"):
        read_policy_provenance(tmp_path)


def test_policy_provenance_drops_the_episode_bookkeeping(tmp_path):
    recording = {**recording_settings(UrFfConfig(backend="mujoco")), "episodes": [0, 1]}
    write_provenance_file(
        tmp_path, {"action_space": "bspline", "episodes": {"0": {}}, "recording": recording}
    )
    provenance = policy_provenance(tmp_path, "local/x")
    assert "episodes" not in provenance and "episodes" not in provenance["recording"]
    assert provenance["dataset"] == {"repo_id": "local/x", "root": str(tmp_path.resolve())}
    assert policy_provenance(tmp_path / "meta", "local/y") is None  # no sidecar: foreign data


# --- the wrapped LeRobot functions ---------------------------------------------------------------------


def test_save_checkpoint_of_lerobot_train_is_wrapped_and_its_signature_pinned():
    import lerobot.common.train_utils as train_utils
    import lerobot.scripts.lerobot_train as lerobot_train

    stock = getattr(train_utils.save_checkpoint, HOOK_MARK)
    assert tuple(inspect.signature(stock).parameters) == SAVE_CHECKPOINT_PARAMETERS
    assert getattr(lerobot_train.save_checkpoint, HOOK_MARK) is stock  # the name lerobot-train calls


def test_the_processor_loader_is_wrapped_and_its_signature_pinned():
    from lerobot.processor import PolicyProcessorPipeline
    from lerobot.processor.pipeline import DataProcessorPipeline

    stock = getattr(DataProcessorPipeline.from_pretrained.__func__, LOAD_MARK)
    assert tuple(inspect.signature(stock).parameters)[1:] == FROM_PRETRAINED_PARAMETERS
    assert getattr(PolicyProcessorPipeline.from_pretrained.__func__, LOAD_MARK) is stock  # an alias


def test_the_async_client_config_is_wrapped_and_its_fields_pinned():
    import importlib.util
    from pathlib import Path

    from lerobot.async_inference.configs import RobotClientConfig

    stock = getattr(RobotClientConfig.__post_init__, CLIENT_MARK)
    assert tuple(inspect.signature(stock).parameters) == ("self",)
    assert tuple(field.name for field in dataclasses.fields(RobotClientConfig)) == CLIENT_CONFIG_FIELDS
    # The client builds the robot from that config, in its own process (where the guard runs). Read,
    # not imported: importing robot_client reconfigures logging and writes logs/ into the working dir.
    client = Path(importlib.util.find_spec("lerobot.async_inference.robot_client").origin).read_text()
    assert "from .configs import RobotClientConfig" in client
    assert "self.robot = make_robot_from_config(config.robot)\n        self.robot.connect()" in client


# --- the guard on loaded policies -------------------------------------------------------------------


def test_ur_ff_refuses_a_mismatched_policy_before_it_moves_and_runs_a_matched_one(tmp_path):
    fd_policy = trained_checkpoint(tmp_path, "fd_policy", recorded_sidecar("finite_difference"))
    position_policy = trained_checkpoint(tmp_path, "position_policy", recorded_sidecar("position"))
    robot = make_robot(tmp_path, "position")
    robot.connect()
    try:
        action = hold_action(robot)
        robot.send_action(action)  # no policy loaded in this process yet
        mismatched = load_processors(fd_policy)
        t = robot.now()
        with pytest.raises(PolicyMismatchError, match="position-only") as refusal:
            robot.send_action(action)
        assert "--robot.allow_mismatched_policy=true" in str(refusal.value)
        assert robot.now() == t  # refused before the simulation stepped
        with pytest.raises(PolicyMismatchError):
            robot.send_action(action)  # and every time after
        del mismatched, refusal
        matched = load_processors(position_policy)  # the newest policy is checked
        assert robot.send_action(action)
        assert robot.now() > t
    finally:
        robot.disconnect()
    del matched


def test_the_ablation_flag_runs_a_mismatched_policy_with_a_warning(tmp_path, caplog):
    fd_policy = trained_checkpoint(tmp_path, "fd_policy", recorded_sidecar("finite_difference"))
    robot = make_robot(tmp_path, "position", allow_mismatched_policy=True)
    robot.connect()
    try:
        action = hold_action(robot)
        processors = load_processors(fd_policy)
        with caplog.at_level(logging.WARNING, logger=guard_module.__name__):
            t = robot.now()
            robot.send_action(action)
            robot.send_action(action)
        assert robot.now() > t
        (warning,) = [r.getMessage() for r in caplog.records if r.name == guard_module.__name__]
        assert "running a mismatched policy (allow_mismatched_policy)" in warning  # once per policy
        assert "with velocity feedforward" in warning and "position-only" in warning
    finally:
        robot.disconnect()
    del processors


def test_a_corrupt_provenance_file_is_refused_naming_it_while_stock_loading_ignores_it(tmp_path):
    model = trained_checkpoint(tmp_path, "policy", recorded_sidecar())
    (model / CHECKPOINT_PROVENANCE_FILE).write_text('{"action_space": "pose",')  # cut short
    processors = load_processors(model)  # the stock loader never reads it
    robot = make_robot(tmp_path, "finite_difference")
    robot.connect()
    try:
        t = robot.now()
        with pytest.raises(PolicyMismatchError, match="is not valid JSON") as refusal:
            robot.send_action(hold_action(robot))
        assert "loaded in this process" in str(refusal.value) and "--robot.policy_provenance" not in str(
            refusal.value
        )
        assert robot.now() == t
    finally:
        robot.disconnect()
    del processors, refusal
