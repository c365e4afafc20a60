"""Every config in configs/lerobot/ parses as its stock CLI parses it, and the simulation configs
agree with each other (rates, cameras, dataset paths), so a user can chain them unchanged."""

from __future__ import annotations

from pathlib import Path

import draccus
import pytest

from tests.e2e.cli import CONFIGS

TELEOP_PORT = "--teleop.port=/dev/ttyUSB0"  # the OMY-L100 port has no default


def record_config():
    from lerobot.scripts.lerobot_record import RecordConfig

    return RecordConfig


def teleoperate_config():
    from lerobot.scripts.lerobot_teleoperate import TeleoperateConfig

    return TeleoperateConfig


def rollout_config():
    from lerobot.rollout import RolloutConfig

    return RolloutConfig


def eval_config():
    from lerobot.configs.eval import EvalPipelineConfig

    return EvalPipelineConfig


# file -> (its CLI's config class, the arguments a user must add)
CASES = {
    "sim_record.yaml": (record_config, []),
    "ur_record.yaml": (record_config, [TELEOP_PORT]),
    "sim_teleoperate.yaml": (teleoperate_config, []),
    "ur_teleoperate.yaml": (teleoperate_config, [TELEOP_PORT]),
    # rollout and eval take the policy from --policy.path; a policy type stands in for it here.
    "sim_rollout.yaml": (rollout_config, ["--policy.type=act"]),
    "ur_rollout.yaml": (rollout_config, ["--policy.type=act"]),
    "sim_eval.yaml": (eval_config, ["--policy.type=act"]),
    "sim_train_act.yaml": (None, []),
}


def parse(name: str):
    """The config in ``name`` as the CLI builds it (lerobot.configs.parser.wrap)."""
    import lerobot_ff  # noqa: F401  (registers ur_ff, ff_scripted, omy_l100, ff_cube_in_hole)

    config_class, args = CASES[name]
    path = str(CONFIGS / name)
    if config_class is None:  # lerobot-train: TrainPipelineConfig has from_pretrained
        from lerobot.configs.train import TrainPipelineConfig

        return TrainPipelineConfig.from_pretrained(path, cli_args=args)
    return draccus.parse(config_class=config_class(), config_path=path, args=args)


def test_every_config_file_has_a_parse_case():
    assert sorted(path.name for path in CONFIGS.glob("*.yaml")) == sorted(CASES)


@pytest.mark.parametrize("name", sorted(CASES))
def test_config_parses_with_its_cli(name):
    config = parse(name)
    robot = getattr(config, "robot", None)
    if robot is not None:
        assert robot.type == "ur_ff"
        assert robot.backend == ("mujoco" if name.startswith("sim_") else "rtde")


def test_sim_configs_agree_on_rates_cameras_and_paths():
    record, teleoperate = parse("sim_record.yaml"), parse("sim_teleoperate.yaml")
    rollout, evaluation, train = (
        parse("sim_rollout.yaml"),
        parse("sim_eval.yaml"),
        parse("sim_train_act.yaml"),
    )
    fps = record.dataset.fps
    assert record.robot.action_fps == record.teleop.rate_hz == fps
    assert teleoperate.robot.action_fps == teleoperate.teleop.rate_hz == teleoperate.fps == fps
    assert rollout.robot.action_fps == rollout.fps == evaluation.env.fps == fps
    assert record.robot.sim_realtime and teleoperate.robot.sim_realtime and rollout.robot.sim_realtime
    assert record.robot.telemetry_dir is None  # ur_ff logs into the dataset's meta/ff_telemetry
    assert (train.dataset.repo_id, Path(train.dataset.root)) == (
        record.dataset.repo_id,
        Path(record.dataset.root),
    )
    cameras = {name: tuple(size) for name, size in record.robot.sim_cameras.items()}
    assert {name: tuple(size) for name, size in rollout.robot.sim_cameras.items()} == cameras
    env = evaluation.env
    assert dict.fromkeys(env.cameras, (env.camera_width, env.camera_height)) == cameras
    assert record.robot.reference_mode == rollout.robot.reference_mode == env.reference_mode
    assert not record.dataset.push_to_hub and not train.policy.push_to_hub


def test_hardware_configs_record_in_stream_mode_and_deploy_pose_targets():
    record, rollout = parse("ur_record.yaml"), parse("ur_rollout.yaml")
    assert record.teleop.type == "omy_l100" and record.robot.reference_mode == "stream"
    assert record.robot.telemetry_dir is None
    assert rollout.robot.reference_mode == "finite_difference"
    assert set(rollout.robot.cameras) == set(record.robot.cameras)
    assert rollout.fps == record.dataset.fps == rollout.robot.action_fps
