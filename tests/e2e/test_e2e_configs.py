"""Every config in configs/lerobot/ parses as its stock CLI parses it, and the simulation configs
agree with each other (rates, cameras, dataset paths), so a user can chain them unchanged."""

from __future__ import annotations

from pathlib import Path

import draccus
import pytest

from tests.helpers.cli import CONFIGS

TELEOP_PORT = "--teleop.port=/dev/ttyUSB0"  # the OMY-L100 port has no default


def record_config():
    from lerobot.scripts.lerobot_record import RecordConfig

    return RecordConfig


def teleoperate_config():
    from lerobot.scripts.lerobot_teleoperate import TeleoperateConfig

    return TeleoperateConfig


def rollout_config():
    import lerobot.scripts.lerobot_rollout  # noqa: F401  (registers the camera types, as the CLI does)
    from lerobot.rollout import RolloutConfig

    return RolloutConfig


def async_client_config():
    from lerobot.async_inference.configs import RobotClientConfig

    return RobotClientConfig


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
    "train_act_cpu.yaml": (None, []),
    "train_pi05_pose.yaml": (None, []),
    "train_pi05_spline.yaml": (None, []),
    "sim_rollout_pi05_rtc.yaml": (rollout_config, ["--policy.type=pi05"]),
    "sim_rollout_pi05_rtc_spline.yaml": (rollout_config, ["--policy.type=pi05"]),
    "ur_rollout_pi05_rtc.yaml": (rollout_config, ["--policy.type=pi05"]),
    "ur_rollout_pi05_rtc_spline.yaml": (rollout_config, ["--policy.type=pi05"]),
    "ur_async_client.yaml": (async_client_config, []),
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
    if name.startswith("train_"):
        assert not config.policy.push_to_hub and config.policy.chunk_size == 50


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


def test_the_async_client_config_drives_the_rollout_robot_at_its_rate():
    from lerobot_ff.robots.ur_ff.async_settings import RECOMMENDED_AGGREGATE, check_async_client

    client, rollout = parse("ur_async_client.yaml"), parse("ur_rollout.yaml")
    check_async_client(client.robot, client.fps, client.aggregate_fn_name)  # no refusal
    assert client.aggregate_fn_name == RECOMMENDED_AGGREGATE[client.robot.reference_mode]
    assert client.robot == rollout.robot and client.fps == rollout.fps


def test_pi05_training_configs_follow_the_paper():
    from lerobot.configs import NormalizationMode

    for name, mode in (("train_pi05_pose.yaml", "pose"), ("train_pi05_spline.yaml", "spline")):
        train = parse(name)
        policy = train.policy
        assert policy.type == "pi05" and str(policy.pretrained_path) == "lerobot/pi05_base"
        assert (policy.dtype, policy.gradient_checkpointing, policy.use_relative_actions) == (
            "bfloat16",
            True,
            False,
        )
        assert (train.steps, train.batch_size) == (40_000, 32)
        assert policy.normalization_mapping["ACTION"] == NormalizationMode.QUANTILES
        assert policy.normalization_mapping["STATE"] == NormalizationMode.QUANTILES
        assert train.dataset.root.endswith("_bspline") == (mode == "spline")
    cpu, pose = parse("train_act_cpu.yaml"), parse("train_pi05_pose.yaml")
    assert (cpu.policy.type, cpu.policy.device) == ("act", "cpu")
    assert (cpu.dataset.repo_id, cpu.dataset.root) == (pose.dataset.repo_id, pose.dataset.root)


RTC_ROLLOUTS = {
    "sim_rollout_pi05_rtc.yaml": "finite_difference",
    "sim_rollout_pi05_rtc_spline.yaml": "spline",
    "ur_rollout_pi05_rtc.yaml": "finite_difference",
    "ur_rollout_pi05_rtc_spline.yaml": "spline",
}


@pytest.mark.parametrize("name", sorted(RTC_ROLLOUTS))
@pytest.mark.parametrize("engine", ["ff_rtc", "rtc"])
def test_rtc_rollout_configs_fit_a_50_action_chunk_with_either_engine(name, engine):
    """The guided prefix is always real leftover (execution_horizon <= queue_threshold), a chunk
    leaves room for the threshold, and --inference.type=rtc takes the same fields."""
    from lerobot.rollout.inference.factory import RTCInferenceConfig

    CASES[name] = (rollout_config, ["--policy.type=pi05", f"--inference.type={engine}"])
    try:
        config = parse(name)
    finally:
        CASES[name] = (rollout_config, ["--policy.type=pi05"])
    inference = config.inference
    assert isinstance(inference, RTCInferenceConfig) and inference.type == engine
    assert config.robot.reference_mode == RTC_ROLLOUTS[name]
    assert config.fps == config.robot.action_fps
    chunk = config.policy.chunk_size  # 50, pi05's default
    assert inference.rtc.execution_horizon <= inference.queue_threshold < chunk
    assert inference.rtc.prefix_attention_schedule.value == "EXP"
    assert inference.queue_threshold / config.fps >= 0.8  # s of queued actions when a chunk is requested
