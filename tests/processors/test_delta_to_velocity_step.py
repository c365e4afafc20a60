"""ff_delta_to_velocity: finite-difference velocity features through LeRobot's pipeline machinery."""

import numpy as np
import pytest
import torch
from lerobot.configs import FeatureType, PipelineFeatureType, PolicyFeature
from lerobot.lerobot_types import TransitionKey
from lerobot.processor import DataProcessorPipeline, ProcessorStepRegistry
from lerobot.processor.converters import create_transition
from scipy.spatial.transform import Rotation

import lerobot_ff  # noqa: F401  (registers the steps)
from lerobot_ff.contracts import ACTION_KEYS, POSE_KEYS, VELOCITY_KEYS
from lerobot_ff.processors import DeltaToVelocityProcessorStep, chunk_velocity

FPS = 30.0


def pose_stream(n: int) -> np.ndarray:
    """(n, 6) poses: a circle in x-y and a rotation about a tilted axis, crossing |rotvec| = pi."""
    t = np.arange(n) / FPS
    position = np.stack([0.4 + 0.1 * np.cos(2 * t), 0.1 * np.sin(2 * t), 0.3 + 0.05 * t], axis=1)
    axis = np.array([0.3, 0.2, 1.0]) / np.linalg.norm([0.3, 0.2, 1.0])
    angle = 2.9 + 0.8 * t  # passes pi, where UR-style rotation vectors wrap
    rotvec = Rotation.from_rotvec(axis * angle[:, None]).as_rotvec()
    return np.hstack([position, rotvec])


def expected_velocity(poses: np.ndarray) -> np.ndarray:
    """Independent reference: translation difference and scipy's relative rotation, times fps."""
    velocity = np.zeros_like(poses)
    velocity[1:, :3] = np.diff(poses[:, :3], axis=0) * FPS
    relative = Rotation.from_rotvec(poses[1:, 3:]) * Rotation.from_rotvec(poses[:-1, 3:]).inv()
    velocity[1:, 3:] = relative.as_rotvec() * FPS
    return velocity


def as_dict(pose: np.ndarray, gripper: float) -> dict:
    return {**{key: float(v) for key, v in zip(POSE_KEYS, pose, strict=True)}, "gripper.pos": gripper}


def test_registered_under_its_name():
    assert ProcessorStepRegistry.get("ff_delta_to_velocity") is DeltaToVelocityProcessorStep


def test_chunk_velocity_matches_scipy_relative_rotation():
    poses = pose_stream(40)
    np.testing.assert_allclose(chunk_velocity(poses, 1 / FPS, None), expected_velocity(poses), atol=1e-9)
    # with the previous pose given, the first element is differenced against it
    tail = chunk_velocity(poses[10:], 1 / FPS, poses[9])
    np.testing.assert_allclose(tail, expected_velocity(poses)[10:], atol=1e-9)


def test_dict_stream_remembers_previous_action_and_reset_clears_it():
    poses = pose_stream(12)
    step = DeltaToVelocityProcessorStep(fps=FPS)
    outputs = [step(create_transition(action=as_dict(p, 0.7)))[TransitionKey.ACTION] for p in poses]
    velocity = np.array([[out[key] for key in VELOCITY_KEYS] for out in outputs])
    np.testing.assert_allclose(velocity, expected_velocity(poses), atol=1e-6)
    assert all(out["gripper.pos"] == 0.7 for out in outputs)
    assert all(
        out[key] == pytest.approx(p[i])
        for out, p in zip(outputs, poses, strict=True)
        for i, key in enumerate(POSE_KEYS)
    )

    step.reset()
    first = step(create_transition(action=as_dict(poses[5], 0.7)))[TransitionKey.ACTION]
    assert [first[key] for key in VELOCITY_KEYS] == [0.0] * 6


def test_chunks_continue_across_calls_per_batch_row():
    poses = np.stack([pose_stream(20), pose_stream(20)[::-1].copy()])  # two streams
    gripper = np.full((2, 20, 1), 0.25)
    chunk = torch.tensor(np.concatenate([poses, gripper], axis=-1), dtype=torch.float64)
    step = DeltaToVelocityProcessorStep(fps=FPS)
    first = step(create_transition(action=chunk[:, :8]))[TransitionKey.ACTION]
    second = step(create_transition(action=chunk[:, 8:]))[TransitionKey.ACTION]
    out = torch.cat([first, second], dim=1).numpy()
    assert out.shape == (2, 20, 13)
    np.testing.assert_array_equal(out[..., :7], chunk.numpy())
    for b in range(2):
        np.testing.assert_allclose(out[b, :, 7:], expected_velocity(poses[b]), atol=1e-9)


def test_single_step_tensors_keep_dtype_and_shape():
    poses = pose_stream(3)
    step = DeltaToVelocityProcessorStep(fps=FPS)
    outs = []
    for pose in poses:
        action = torch.tensor([[*pose, 1.0]], dtype=torch.float32)  # (B=1, A)
        out = step(create_transition(action=action))[TransitionKey.ACTION]
        assert out.shape == (1, 13) and out.dtype == torch.float32
        outs.append(out[0, 7:].numpy())
    np.testing.assert_allclose(np.array(outs), expected_velocity(poses.astype(np.float32)), atol=1e-3)


def test_none_action_passes_through():
    step = DeltaToVelocityProcessorStep()
    transition = create_transition(action=None, observation={"x.pos": 1.0})
    assert step(transition) is transition


def test_bad_inputs_are_named():
    step = DeltaToVelocityProcessorStep()
    with pytest.raises(ValueError, match=r"lacks the keys \['rz.pos'\]"):
        step(create_transition(action={key: 0.0 for key in POSE_KEYS[:5]}))
    with pytest.raises(ValueError, match="A = 7 columns"):
        step(create_transition(action=torch.zeros(2, 5)))
    with pytest.raises(ValueError, match="fps must be positive"):
        DeltaToVelocityProcessorStep(fps=0)


def test_transform_features_for_robot_and_policy_features():
    step = DeltaToVelocityProcessorStep()
    robot_features = {
        PipelineFeatureType.ACTION: {key: float for key in ACTION_KEYS},
        PipelineFeatureType.OBSERVATION: {},
    }
    out = step.transform_features(robot_features)
    assert list(out[PipelineFeatureType.ACTION]) == [*ACTION_KEYS, *VELOCITY_KEYS]
    assert all(out[PipelineFeatureType.ACTION][key] is float for key in VELOCITY_KEYS)
    policy_features = {
        PipelineFeatureType.ACTION: {"action": PolicyFeature(type=FeatureType.ACTION, shape=(7,))}
    }
    out = step.transform_features(policy_features)
    assert out[PipelineFeatureType.ACTION]["action"].shape == (13,)


def test_save_and_load_round_trip(tmp_path):
    names = [*POSE_KEYS, "gripper.pos", "extra.pos"]
    pipeline = DataProcessorPipeline(
        steps=[DeltaToVelocityProcessorStep(fps=15.0, action_names=names)], name="ff"
    )
    pipeline.save_pretrained(tmp_path)
    loaded = DataProcessorPipeline.from_pretrained(tmp_path, config_filename="ff.json")
    (step,) = loaded.steps
    assert isinstance(step, DeltaToVelocityProcessorStep)
    assert step.get_config() == {"fps": 15.0, "action_names": names}
    poses = pose_stream(4)
    for pose in poses:
        out = loaded.process_action(torch.tensor([[*pose, 0.0, 9.0]]))
    np.testing.assert_allclose(out[0, 8:].numpy(), expected_velocity(poses)[-1] / 2, atol=1e-5)
