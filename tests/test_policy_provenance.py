"""A checkpoint carries its dataset's provenance (``ff_policy_provenance`` in policy_preprocessor.json)
and ``ur_ff`` checks it before a loaded policy's first action: the real LeRobot save/load path
(``make_pre_post_processors(..., pretrained_path=...)``, what lerobot-rollout, lerobot-record and
lerobot-eval call) and a real ``ur_ff`` on MuJoCo (lock-step)."""

import gc
import inspect
import json
import logging

import pytest

from lerobot_ff import rendezvous
from lerobot_ff.contracts import POSE_KEYS
from lerobot_ff.policy_provenance import (
    HOOK_MARK,
    PREPROCESSOR_FILE,
    SAVE_CHECKPOINT_PARAMETERS,
    STEP_NAME,
    PolicyProvenanceStep,
    attach_provenance,
    policy_provenance,
    read_policy_provenance,
)
from lerobot_ff.robots.ur_ff import UrFf, UrFfConfig
from lerobot_ff.robots.ur_ff import policy_guard as guard_module
from lerobot_ff.robots.ur_ff.policy_guard import PolicyMismatchError
from lerobot_ff.robots.ur_ff.recording import recording_settings

FPS = 15.0  # Hz


@pytest.fixture(autouse=True)
def no_policy_loaded():
    """Policies of earlier tests are gone (the rendezvous holds them weakly), so ``ur_ff`` checks this test's."""
    gc.collect()
    assert rendezvous.policy() is None


def recorded_provenance(mode: str = "finite_difference") -> dict:
    config = UrFfConfig(backend="mujoco", reference_mode=mode, action_fps=FPS)
    return {
        "action_space": "pose",
        "recording": recording_settings(config),
        "dataset": {"repo_id": "local/x"},
    }


def save_act_checkpoint(folder, provenance: dict | None, with_step: bool = True):
    """A checkpoint's processor files as lerobot-train writes them: ACT's stock pipelines, plus the
    provenance step (``with_step``; without it, a checkpoint from before lerobot-ff had one)."""
    from lerobot.policies import make_pre_post_processors
    from lerobot.policies.act.configuration_act import ACTConfig

    config = ACTConfig(device="cpu")
    preprocessor, postprocessor = make_pre_post_processors(config, dataset_stats={})
    if with_step:
        attach_provenance(preprocessor, provenance)
    preprocessor.save_pretrained(folder)
    postprocessor.save_pretrained(folder)
    return config


def load_processors(folder, config):
    """What lerobot-rollout does with ``--policy.path``."""
    from lerobot.policies import make_pre_post_processors

    return make_pre_post_processors(config, pretrained_path=str(folder))


def make_robot(tmp_path, mode: str, **overrides) -> UrFf:
    config = UrFfConfig(
        backend="mujoco",
        sim_seed=0,
        reference_mode=mode,
        action_fps=FPS,
        calibration_dir=tmp_path / "calibration",
        **overrides,
    )
    return UrFf(config)


def hold_action(robot: UrFf) -> dict:
    observation = robot.get_observation()
    return {**{key: observation[key] for key in POSE_KEYS}, "gripper.pos": 0.0}


def test_the_provenance_step_survives_save_and_the_stock_load(tmp_path):
    provenance = recorded_provenance()
    config = save_act_checkpoint(tmp_path, provenance)
    saved = json.loads((tmp_path / PREPROCESSOR_FILE).read_text())
    assert [step["registry_name"] for step in saved["steps"]][-1] == STEP_NAME
    assert read_policy_provenance(tmp_path) == provenance
    preprocessor, _ = load_processors(tmp_path, config)
    (step,) = [step for step in preprocessor.steps if isinstance(step, PolicyProvenanceStep)]
    assert step.provenance == provenance
    assert rendezvous.policy() is step  # the newest loaded policy, where ur_ff's guard finds it
    transition = {"observation": {"x": 1}}
    assert step(transition) is transition  # it changes nothing


def test_a_checkpoint_without_the_step_has_no_provenance_and_is_not_checked(tmp_path):
    """Old checkpoints (before lerobot-ff, or of other projects) load as before: nothing to check."""
    config = save_act_checkpoint(tmp_path, None, with_step=False)
    assert read_policy_provenance(tmp_path) is None
    preprocessor, _ = load_processors(tmp_path, config)
    assert not any(isinstance(step, PolicyProvenanceStep) for step in preprocessor.steps)
    assert rendezvous.policy() is None


def test_policy_provenance_drops_the_episode_bookkeeping(tmp_path):
    from lerobot_ff.contracts import write_provenance_file

    recording = {**recording_settings(UrFfConfig(backend="mujoco")), "episodes": [0, 1]}
    write_provenance_file(
        tmp_path, {"action_space": "bspline", "episodes": {"0": {}}, "recording": recording}
    )
    provenance = policy_provenance(tmp_path, "local/x")
    assert "episodes" not in provenance and "episodes" not in provenance["recording"]
    assert provenance["dataset"] == {"repo_id": "local/x", "root": str(tmp_path.resolve())}
    assert policy_provenance(tmp_path / "meta", "local/y") is None  # no sidecar: foreign data


def test_save_checkpoint_of_lerobot_train_is_wrapped_and_its_signature_pinned():
    import lerobot.common.train_utils as train_utils
    import lerobot.scripts.lerobot_train as lerobot_train

    stock = getattr(train_utils.save_checkpoint, HOOK_MARK)
    assert tuple(inspect.signature(stock).parameters) == SAVE_CHECKPOINT_PARAMETERS
    assert getattr(lerobot_train.save_checkpoint, HOOK_MARK) is stock  # the name lerobot-train calls


def test_ur_ff_refuses_a_mismatched_policy_before_it_moves_and_runs_a_matched_one(tmp_path):
    config = save_act_checkpoint(tmp_path / "fd_policy", recorded_provenance("finite_difference"))
    robot = make_robot(tmp_path, "position")
    robot.connect()
    try:
        action = hold_action(robot)
        robot.send_action(action)  # no policy loaded in this process yet (or an earlier one that passed)
        mismatched = load_processors(tmp_path / "fd_policy", config)
        t = robot.now()
        with pytest.raises(PolicyMismatchError, match="position-only") as refusal:
            robot.send_action(action)
        assert "--robot.allow_mismatched_policy=true" in str(refusal.value)
        assert robot.now() == t  # refused before the simulation stepped
        with pytest.raises(PolicyMismatchError):
            robot.send_action(action)  # and every time after
        del mismatched, refusal
        save_act_checkpoint(tmp_path / "position_policy", recorded_provenance("position"))
        matched = load_processors(tmp_path / "position_policy", config)  # the newest policy is checked
        assert robot.send_action(action)
        assert robot.now() > t
    finally:
        robot.disconnect()
    del matched


def test_the_ablation_flag_runs_a_mismatched_policy_with_a_warning(tmp_path, caplog):
    config = save_act_checkpoint(tmp_path / "fd_policy", recorded_provenance("finite_difference"))
    robot = make_robot(tmp_path, "position", allow_mismatched_policy=True)
    robot.connect()
    try:
        action = hold_action(robot)
        processors = load_processors(tmp_path / "fd_policy", config)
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
