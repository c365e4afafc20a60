"""WrenchConditioner (bias, payload, frame, low-pass, dead band) and TelemetryLog (chunks, ring)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from lerobot_ff.control import TelemetryLog, WrenchConditioner, payload_gravity

DT = 0.002


def test_bias_is_averaged_then_subtracted():
    conditioner = WrenchConditioner(bias_samples=10)
    rng = np.random.default_rng(0)
    bias = np.array([3.0, -2.0, 5.0, 0.1, 0.2, -0.3])
    pose = np.zeros(6)
    for _ in range(10):
        assert np.all(conditioner(bias + rng.normal(0, 0.01, 6), pose, DT) == 0.0)
    assert not conditioner.zeroing
    np.testing.assert_allclose(conditioner.bias, bias, atol=0.01)
    push = np.array([10.0, 0, 0, 0, 0, 1.0])
    np.testing.assert_allclose(conditioner(bias + push, pose, DT), push, atol=0.02)
    conditioner.reset()
    assert conditioner.zeroing


def test_deadband_is_continuous_and_zeroes_small_values():
    conditioner = WrenchConditioner(deadband=(2.0, 0.2))
    out = conditioner(np.array([1.5, -3.0, 2.0, 0.1, -0.5, 0.0]), np.zeros(6), DT)
    np.testing.assert_allclose(out, [0.0, -1.0, 0.0, 0.0, -0.3, 0.0])


def test_low_pass_step_response():
    conditioner = WrenchConditioner(cutoff_hz=5.0)
    pose = np.zeros(6)
    conditioner(np.zeros(6), pose, DT)
    step = np.array([10.0, 0, 0, 0, 0, 0])
    tau = 1 / (2 * np.pi * 5.0)
    for _ in range(int(round(tau / DT))):
        out = conditioner(step, pose, DT)[0]
    assert out == pytest.approx(10.0 * (1 - np.exp(-1)), rel=0.02)


def test_tool_frame_wrench_is_rotated_to_base():
    rotvec = np.array([0.3, -1.2, 2.5])
    pose = np.concatenate([[0.4, 0.1, 0.3], rotvec])
    tool = np.array([1.0, 2.0, 3.0, 0.1, 0.2, 0.3])
    out = WrenchConditioner(frame="tool")(tool, pose, DT)
    rotation = Rotation.from_rotvec(rotvec).as_matrix()
    np.testing.assert_allclose(out, np.concatenate([rotation @ tool[:3], rotation @ tool[3:]]), atol=1e-12)


@pytest.mark.parametrize("frame", ["tool", "base"])
def test_payload_gravity_is_compensated_at_any_orientation(frame):
    mass, cog = 1.2, np.array([0.0, 0.02, 0.08])
    model = payload_gravity(mass, cog, frame=frame)
    conditioner = WrenchConditioner(frame=frame, payload=model)
    for rotvec in ([0, 0, 0], [0, 3.1, 0], [1.0, 0.5, -0.7]):
        pose = np.concatenate([[0.4, 0.0, 0.3], rotvec])
        rotation = Rotation.from_rotvec(rotvec).as_matrix()
        weight = mass * np.array([0, 0, -9.81])
        if frame == "tool":
            force = rotation.T @ weight
            measured = np.concatenate([force, np.cross(cog, force)])
        else:
            measured = np.concatenate([weight, np.cross(rotation @ cog, weight)])
        np.testing.assert_allclose(conditioner(measured, pose, DT), 0.0, atol=1e-12)


def test_pass_through_path_equals_the_general_path():
    """Base frame, no payload, filter or band: the one-subtraction path gives what the general
    path gives, bias removal, NaN zeroed by the band and infinities kept included."""
    fast, general = WrenchConditioner(bias_samples=3), WrenchConditioner(bias_samples=3)
    general._passthrough = lambda: False
    rng = np.random.default_rng(1)
    samples = [rng.normal(0, 5, 6) for _ in range(8)]
    samples[5][2], samples[6][4] = np.nan, np.inf
    for sample in samples:
        np.testing.assert_array_equal(fast(sample, np.zeros(6), DT), general(sample, np.zeros(6), DT))
    np.testing.assert_array_equal(fast.bias, general.bias)
    assert np.any(fast.bias != 0.0)


def test_bad_conditioner_arguments():
    with pytest.raises(ValueError, match="frame"):
        WrenchConditioner(frame="flange")
    with pytest.raises(ValueError, match="deadband"):
        WrenchConditioner(deadband=(-1.0, 0.0))
    with pytest.raises(ValueError, match="cutoff_hz"):
        WrenchConditioner(cutoff_hz=0.0)


def row(log, k):
    v = np.full(6, float(k))
    log.append(0.002 * k, v, v, v, v, v, v, v, k % 3, 0.5)


def test_telemetry_chunks_and_ring(tmp_path):
    log = TelemetryLog(chunk_rows=10)
    for k in range(25):
        row(log, k)
    arrays = log.arrays(t0=0.01)
    assert len(log) == 25 and arrays["x"].shape == (25, 6)
    np.testing.assert_allclose(arrays["t"], 0.002 * np.arange(25) - 0.01)
    np.testing.assert_array_equal(arrays["limit_flags"], np.arange(25) % 3)
    ring = TelemetryLog(chunk_rows=10, max_rows=20)
    for k in range(45):
        row(ring, k)
    kept = ring.arrays()["x"][:, 0]
    assert ring.dropped_rows == 30 and len(ring) == 15 and kept[0] == 30 and kept[-1] == 44
    with np.load(log.save(tmp_path / "a" / "episode_000003.npz")) as data:
        np.testing.assert_array_equal(data["command"][:, 0], np.arange(25))
    with pytest.raises(ValueError, match="max_rows"):
        TelemetryLog(chunk_rows=10, max_rows=5)


def test_telemetry_tail_since_a_time():
    """``arrays(since=t)``: the rows from t on (also across and within chunks), on the same shift."""
    log = TelemetryLog(chunk_rows=10)
    for k in range(25):
        row(log, k)
    for first in (0, 9, 10, 17, 24):
        tail = log.arrays(t0=0.01, since=0.002 * first - 1e-9)
        np.testing.assert_array_equal(tail["x"][:, 0], np.arange(first, 25))
        np.testing.assert_allclose(tail["t"], 0.002 * np.arange(first, 25) - 0.01)
        assert all(len(values) == 25 - first for values in tail.values())
    assert len(log.arrays(since=1.0)["t"]) == 0


def test_telemetry_keeps_each_vector_field_apart():
    log = TelemetryLog(chunk_rows=4)
    names = ("x_d", "xd_d", "xdd_d", "x", "xd", "wrench", "command")
    for k in range(6):
        log.append(0.002 * k, *(np.arange(6.0) + 100 * field + k for field in range(len(names))), 0, 0.0)
    arrays = log.arrays()
    for field, name in enumerate(names):
        assert arrays[name].shape == (6, 6) and arrays[name].flags.c_contiguous
        np.testing.assert_array_equal(arrays[name], np.arange(6.0) + 100 * field + np.arange(6)[:, None])
