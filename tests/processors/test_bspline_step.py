"""ff_bspline: decoding streamed control points through LeRobot's pipeline machinery."""

import numpy as np
import pytest
import torch
from lerobot.configs import FeatureType, PipelineFeatureType, PolicyFeature
from lerobot.lerobot_types import TransitionKey
from lerobot.processor import DataProcessorPipeline, ProcessorStepRegistry
from lerobot.processor.converters import create_transition
from scipy.spatial.transform import Rotation

import lerobot_ff  # noqa: F401  (registers the steps)
from lerobot_ff.contracts import ACCELERATION_KEYS, ACTION_KEYS, POSE_KEYS, VELOCITY_KEYS
from lerobot_ff.processors import BSplineProcessorStep
from lerobot_ff.trajectory import UniformCubicBSpline

FPS = 30.0
H = 1 / FPS


def control_points(n: int, seed: int = 0) -> np.ndarray:
    """(n, 6) smooth control points: positions (m) and rotation vectors (rad) near |r| = 2."""
    rng = np.random.default_rng(seed)
    steps = rng.normal(0, [0.004, 0.004, 0.004, 0.02, 0.02, 0.02], (n, 6))
    return np.array([0.4, 0.0, 0.3, 1.2, 1.2, 1.0]) + np.cumsum(steps, axis=0)


def expected_curve(rest: np.ndarray, points: np.ndarray) -> UniformCubicBSpline:
    """The batch spline of the stream: P_-1 = P_0 = P_1 = rest, then the pushed points, knot j at j h."""
    return UniformCubicBSpline(t0=-H, h=H, control_points=np.vstack([np.tile(rest, (3, 1)), points]))


def numeric_angular_velocity(curve: UniformCubicBSpline, t: np.ndarray, delta: float = 1e-5) -> np.ndarray:
    """Base-frame angular velocity log(R(t + d) R(t - d)^T) / 2d from the rotation-vector curve."""
    after = Rotation.from_rotvec(curve(t + delta)[:, 3:])
    before = Rotation.from_rotvec(curve(t - delta)[:, 3:])
    return (after * before.inv()).as_rotvec() / (2 * delta)


def as_dict(point: np.ndarray, gripper: float = 0.5) -> dict:
    return {**{key: float(v) for key, v in zip(POSE_KEYS, point, strict=True)}, "gripper.pos": gripper}


def run_dicts(step: BSplineProcessorStep, points: np.ndarray, observation=None) -> list[dict]:
    outputs = []
    for k, point in enumerate(points):
        transition = create_transition(action=as_dict(point), observation=observation if k == 0 else None)
        outputs.append(step(transition)[TransitionKey.ACTION])
    return outputs


def columns(outputs: list[dict], keys) -> np.ndarray:
    return np.array([[out[key] for key in keys] for out in outputs])


def test_registered_under_its_name():
    assert ProcessorStepRegistry.get("ff_bspline") is BSplineProcessorStep


def test_dict_stream_evaluates_the_spline_at_frame_times():
    points = control_points(40)
    rest = points[0] + np.array([0.01, 0, 0, 0, 0, 0.05])
    observation = {**as_dict(rest), "observation.images.front": np.zeros((4, 4, 3))}
    outputs = run_dicts(BSplineProcessorStep(fps=FPS), points, observation)
    curve = expected_curve(rest, points)
    t = np.arange(len(points)) * H
    np.testing.assert_allclose(columns(outputs, POSE_KEYS), curve(t), atol=1e-12)
    velocity = columns(outputs, VELOCITY_KEYS)
    np.testing.assert_allclose(velocity[:, :3], curve(t, 1)[:, :3], atol=1e-10)
    np.testing.assert_allclose(velocity[:, 3:], numeric_angular_velocity(curve, t), atol=1e-5)
    # at frame 0 the curve is at rest at the observed pose
    np.testing.assert_allclose(columns(outputs, POSE_KEYS)[0], rest, atol=1e-12)
    np.testing.assert_allclose(velocity[0], 0.0, atol=1e-12)
    assert all(out["gripper.pos"] == 0.5 for out in outputs)
    assert not any(key in outputs[0] for key in ACCELERATION_KEYS)


def test_without_observation_the_curve_rests_at_the_first_point():
    points = control_points(10)
    outputs = run_dicts(BSplineProcessorStep(fps=FPS), points)
    curve = expected_curve(points[0], points)
    np.testing.assert_allclose(columns(outputs, POSE_KEYS), curve(np.arange(10) * H), atol=1e-12)


def test_chunks_continue_across_calls_and_match_the_dict_stream():
    streams = np.stack([control_points(24, seed) for seed in (1, 2)])
    chunk = torch.tensor(np.concatenate([streams, np.full((2, 24, 1), 0.9)], axis=-1))
    step = BSplineProcessorStep(fps=FPS, acceleration=True)
    out = torch.cat(
        [
            step(create_transition(action=chunk[:, s]))[TransitionKey.ACTION]
            for s in (slice(0, 10), slice(10, 24))
        ],
        dim=1,
    ).numpy()
    assert out.shape == (2, 24, 7 + 12)
    np.testing.assert_array_equal(out[..., 6], 0.9)
    for b in range(2):
        reference = run_dicts(BSplineProcessorStep(fps=FPS, acceleration=True), streams[b])
        np.testing.assert_allclose(out[b, :, :6], columns(reference, POSE_KEYS), atol=1e-12)
        np.testing.assert_allclose(out[b, :, 7:13], columns(reference, VELOCITY_KEYS), atol=1e-12)
        np.testing.assert_allclose(out[b, :, 13:], columns(reference, ACCELERATION_KEYS), atol=1e-12)
        curve = expected_curve(streams[b, 0], streams[b])
        np.testing.assert_allclose(out[b, :, 13:16], curve(np.arange(24) * H, 2)[:, :3], atol=1e-9)


def test_single_step_tensor_keeps_dtype():
    step = BSplineProcessorStep(fps=FPS)
    out = step(create_transition(action=torch.tensor([*control_points(1)[0], 1.0], dtype=torch.float32)))
    action = out[TransitionKey.ACTION]
    assert action.shape == (13,) and action.dtype == torch.float32


def test_reset_starts_a_new_stream():
    points = control_points(12)
    step = BSplineProcessorStep(fps=FPS)
    run_dicts(step, points)
    step.reset()
    again = run_dicts(step, points[5:])
    fresh = run_dicts(BSplineProcessorStep(fps=FPS), points[5:])
    np.testing.assert_allclose(
        columns(again, POSE_KEYS + VELOCITY_KEYS), columns(fresh, POSE_KEYS + VELOCITY_KEYS)
    )


def test_rate_limit_clips_control_point_steps():
    points = control_points(6)
    points[3, 0] += 0.5  # a 0.5 m jump in x
    limited = columns(run_dicts(BSplineProcessorStep(fps=FPS, max_point_step=0.01), points), POSE_KEYS)
    free = columns(run_dicts(BSplineProcessorStep(fps=FPS), points), POSE_KEYS)
    assert np.max(np.abs(np.diff(free[:, 0]))) > 0.05
    assert np.max(np.abs(np.diff(limited[:, 0]))) < 0.011


def test_none_action_passes_through():
    transition = create_transition(action=None)
    assert BSplineProcessorStep()(transition) is transition


def test_bad_configuration_and_inputs_are_named():
    with pytest.raises(ValueError, match="fps must be positive"):
        BSplineProcessorStep(fps=-1)
    with pytest.raises(ValueError, match="lookahead"):
        BSplineProcessorStep(lookahead=0)
    with pytest.raises(ValueError, match="A = 7 columns"):
        BSplineProcessorStep()(create_transition(action=torch.zeros(1, 3, 6)))


def test_transform_features_adds_velocity_and_optional_acceleration():
    robot = {PipelineFeatureType.ACTION: {key: float for key in ACTION_KEYS}}
    out = BSplineProcessorStep().transform_features(robot)
    assert list(out[PipelineFeatureType.ACTION]) == [*ACTION_KEYS, *VELOCITY_KEYS]
    out = BSplineProcessorStep(acceleration=True).transform_features(robot)
    assert list(out[PipelineFeatureType.ACTION]) == [*ACTION_KEYS, *VELOCITY_KEYS, *ACCELERATION_KEYS]
    policy = {PipelineFeatureType.ACTION: {"action": PolicyFeature(type=FeatureType.ACTION, shape=(7,))}}
    assert BSplineProcessorStep(acceleration=True).transform_features(policy)[PipelineFeatureType.ACTION][
        "action"
    ].shape == (19,)


def test_save_and_load_round_trip(tmp_path):
    step = BSplineProcessorStep(fps=15.0, acceleration=True, max_point_step=[0.1] * 6)
    DataProcessorPipeline(steps=[step], name="ff_spline").save_pretrained(tmp_path)
    loaded = DataProcessorPipeline.from_pretrained(tmp_path, config_filename="ff_spline.json")
    (loaded_step,) = loaded.steps
    assert isinstance(loaded_step, BSplineProcessorStep)
    assert loaded_step.get_config() == step.get_config()
    points = torch.tensor(np.concatenate([control_points(8), np.zeros((8, 1))], axis=1))[None]
    np.testing.assert_allclose(
        loaded.process_action(points).numpy(),
        step(create_transition(action=points))[TransitionKey.ACTION].numpy(),
    )
