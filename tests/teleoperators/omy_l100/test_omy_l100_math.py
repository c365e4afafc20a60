"""The OMY-L100's pure pieces: forward kinematics, tick/angle maps, frame calibration, clutch, decimation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from lerobot_ff.teleoperators.omy_l100.bus import usb_latency_timer_ms
from lerobot_ff.teleoperators.omy_l100.clutch import Clutch, relative_target
from lerobot_ff.teleoperators.omy_l100.kinematics import (
    HANDLE_TCP_OFFSET_M,
    JOINT_AXES,
    JOINT_ORIGINS_M,
    forward_kinematics,
    handle_pose,
)
from lerobot_ff.teleoperators.omy_l100.mapping import (
    check_engage,
    frame_calibration,
    homing_offsets_for_pose,
    map_to_robot,
    pose_distance,
    radians_to_ticks,
    ticks_to_radians,
    trigger_fraction,
)
from lerobot_ff.teleoperators.omy_l100.stream import Decimator
from lerobot_ff.trajectory.so3 import rotation_matrix

RNG = np.random.default_rng(7)


def _mjcf_from_chain() -> str:
    """A MuJoCo model of the same chain: nested bodies at the joint origins, hinges on the axes."""
    xml = ""
    for origin, axis in zip(JOINT_ORIGINS_M[::-1], JOINT_AXES[::-1], strict=True):
        inner = xml or '<site name="tcp" pos="{} {} {}"/>'.format(*HANDLE_TCP_OFFSET_M)
        xml = (
            f'<body pos="{origin[0]} {origin[1]} {origin[2]}">'
            f'<joint type="hinge" axis="{axis[0]} {axis[1]} {axis[2]}"/>'
            f'<geom type="sphere" size="0.01" mass="0.1"/>{inner}</body>'
        )
    return f"<mujoco><worldbody>{xml}</worldbody></mujoco>"


def test_fk_matches_mujoco_on_the_same_chain():
    mujoco = pytest.importorskip("mujoco")
    model = mujoco.MjModel.from_xml_string(_mjcf_from_chain())
    data = mujoco.MjData(model)
    for _ in range(50):
        q = RNG.uniform(-math.pi, math.pi, 6)
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        position, rotation = forward_kinematics(q)
        np.testing.assert_allclose(position, data.site_xpos[0], atol=1e-12)
        np.testing.assert_allclose(rotation, data.site_xmat[0].reshape(3, 3), atol=1e-12)


def test_fk_known_poses():
    # Zero pose: arm upright; the handle hangs 0.171 m in front (-y) of the base axis.
    position, rotation = forward_kinematics(np.zeros(6))
    np.testing.assert_allclose(
        position, [0.0, -0.0525 + 0.0525 - 0.046 - 0.125, 0.094 + 0.2658 + 0.222 + 0.0445 - 0.0255]
    )
    np.testing.assert_allclose(rotation, np.eye(3), atol=1e-15)
    # Joint 1 at +90 deg turns everything about the base z axis.
    np.testing.assert_allclose(
        forward_kinematics([math.pi / 2, 0, 0, 0, 0, 0])[0], [0.171, 0.0, 0.6008], atol=1e-12
    )
    # Joint 2 at +90 deg (about y) tips the arm towards +x around the shoulder at z = 0.094 m.
    np.testing.assert_allclose(
        forward_kinematics([0, math.pi / 2, 0, 0, 0, 0])[0], [0.6008 - 0.094, -0.171, 0.094], atol=1e-12
    )


def test_handle_pose_rotvec_and_bad_input():
    q = RNG.uniform(-1, 1, 6)
    pose = handle_pose(q)
    np.testing.assert_allclose(
        Rotation.from_rotvec(pose[3:]).as_matrix(), forward_kinematics(q)[1], atol=1e-12
    )
    with pytest.raises(ValueError, match="6 finite joint angles"):
        handle_pose(np.zeros(5))
    with pytest.raises(ValueError, match="6 finite joint angles"):
        handle_pose([0, 0, np.nan, 0, 0, 0])


def test_ticks_and_homing_offsets():
    np.testing.assert_allclose(ticks_to_radians([2048, 3072, 1024], 4096), [0.0, math.pi / 2, -math.pi / 2])
    angles = RNG.uniform(-3, 3, 20)
    np.testing.assert_allclose(
        ticks_to_radians(radians_to_ticks(angles, 4096), 4096), angles, atol=math.pi / 4096
    )
    raw = np.array([100, -3000, 5000])
    pose = np.radians([0.0, 30.0, -45.0])
    offsets = homing_offsets_for_pose(raw, pose, 4096)
    np.testing.assert_allclose(ticks_to_radians(raw + offsets, 4096), pose, atol=math.pi / 4096)
    with pytest.raises(ValueError, match="same shape"):
        homing_offsets_for_pose(raw, pose[:2], 4096)


def test_trigger_fraction_either_direction():
    assert trigger_fraction(2048, 2048, 1148) == 0.0
    assert trigger_fraction(1598, 2048, 1148) == pytest.approx(0.5)
    assert trigger_fraction(900, 2048, 1148) == 1.0  # clipped
    assert trigger_fraction(2498, 2048, 2948) == pytest.approx(0.5)
    with pytest.raises(ValueError, match="equal open and closed"):
        trigger_fraction(0, 2048, 2048)


def test_frame_calibration_maps_a_onto_the_robot_and_the_stroke_onto_its_direction():
    true_yaw = 2.2
    handle_a = handle_pose([0.1, 0.6, 0.9, 0.5, 0.2, -0.3])
    stroke = np.array([0.2, 0.0, 0.0])
    direction_robot = rotation_matrix([0, 0, true_yaw]) @ np.array([1.0, 0.0, 0.0])
    robot_a = np.array([0.4, -0.1, 0.3, math.pi, 0.0, 0.0])
    base_pose, tool_rotvec = frame_calibration(handle_a, handle_a[:3] + stroke, robot_a, direction_robot)
    np.testing.assert_allclose(base_pose[3:], [0, 0, true_yaw], atol=1e-12)
    mapped_a = map_to_robot(handle_a, base_pose, tool_rotvec)
    distance, angle = pose_distance(mapped_a, robot_a)
    assert distance < 1e-12 and angle < 1e-9
    moved = handle_a.copy()
    moved[:3] += stroke
    np.testing.assert_allclose(
        map_to_robot(moved, base_pose, tool_rotvec)[:3] - robot_a[:3], 0.2 * direction_robot, atol=1e-12
    )
    with pytest.raises(ValueError, match="at least 50 mm"):
        frame_calibration(handle_a, handle_a[:3] + [0.01, 0, 0.3], robot_a, direction_robot)
    with pytest.raises(ValueError, match="horizontal component"):
        frame_calibration(handle_a, handle_a[:3] + stroke, robot_a, [0.0, 0.0, 1.0])


def test_check_engage_names_the_gap():
    robot = np.array([0.4, 0.0, 0.3, math.pi, 0.0, 0.0])
    near = robot + [0.02, 0, 0, 0, 0, 0]
    check_engage(near, robot, max_distance_m=0.05, max_angle_rad=0.2)
    with pytest.raises(ValueError, match=r"position 200 mm > 50 mm"):
        check_engage(robot + [0, 0.2, 0, 0, 0, 0], robot, max_distance_m=0.05, max_angle_rad=0.2)
    tilted = robot.copy()
    tilted[3:] = (Rotation.from_rotvec([0.5, 0, 0]) * Rotation.from_rotvec(robot[3:])).as_rotvec()
    with pytest.raises(ValueError, match=r"orientation 29 deg > 11 deg"):
        check_engage(tilted, robot, max_distance_m=0.05, max_angle_rad=0.2)
    check_engage(robot + [0, 5.0, 0, 0, 0, 0], robot, max_distance_m=None, max_angle_rad=None)
    with pytest.raises(ValueError, match=r"robot TCP pose must have shape \(6,\)"):
        check_engage(near, robot[:5], 0.05, 0.2)


def test_relative_target_starts_at_anchor_and_scales_translation_only():
    anchor = np.array([0.5, 0.1, 0.2, 0.0, math.pi, 0.0])
    mapped_0 = handle_pose([0.1, 0.5, 0.8, 0.4, 0.3, -0.2])
    np.testing.assert_allclose(relative_target(mapped_0, mapped_0, anchor, 0.5), anchor, atol=1e-12)
    # Velocities: translation scaled by s, angular velocity unchanged.
    q0, qdot, dt = np.array([0.1, 0.5, 0.8, 0.4, 0.3, -0.2]), RNG.normal(size=6), 1e-6
    before = relative_target(handle_pose(q0), mapped_0, anchor, 0.5)
    after = relative_target(handle_pose(q0 + qdot * dt), mapped_0, anchor, 0.5)
    mapped_v = (handle_pose(q0 + qdot * dt)[:3] - handle_pose(q0)[:3]) / dt
    np.testing.assert_allclose((after[:3] - before[:3]) / dt, 0.5 * mapped_v, rtol=1e-5)
    omega_target = (Rotation.from_rotvec(after[3:]) * Rotation.from_rotvec(before[3:]).inv()).as_rotvec() / dt
    omega_mapped = (
        Rotation.from_rotvec(handle_pose(q0 + qdot * dt)[3:])
        * Rotation.from_rotvec(handle_pose(q0)[3:]).inv()
    ).as_rotvec() / dt
    np.testing.assert_allclose(omega_target, omega_mapped, rtol=1e-5)


def test_clutch_engages_at_the_anchor_and_holds_the_last_target():
    clutch = Clutch(translation_scale=1.0, max_distance_m=0.1, max_angle_rad=0.5)
    robot = np.array([0.4, 0.0, 0.3, math.pi, 0.0, 0.0])
    assert clutch.target(robot) is None and clutch.command() is None  # nothing known yet
    clutch.hold(robot, replace=False)
    with pytest.raises(ValueError, match="refusing to engage"):
        clutch.engage(robot + [0.5, 0, 0, 0, 0, 0], robot)
    assert not clutch.engaged
    np.testing.assert_allclose(clutch.command(), robot)
    mapped = robot + [0.02, 0.0, 0.0, 0.0, 0.0, 0.0]
    clutch.engage(mapped, robot)
    np.testing.assert_allclose(clutch.command(), robot)  # no jump at engage
    # A leader rotation through pi about x: the target's rotation vector stays continuous.
    previous = robot[3:]
    for angle in np.linspace(0.0, 0.4, 9):
        turned = mapped.copy()
        turned[3:] = (Rotation.from_rotvec([angle, 0, 0]) * Rotation.from_rotvec(mapped[3:])).as_rotvec()
        target = clutch.target(turned)
        assert np.linalg.norm(target[3:] - previous) < 0.06
        previous = target[3:]
    clutch.disengage()
    np.testing.assert_allclose(clutch.command(), target)  # the robot holds the last target
    clutch.hold(robot, replace=False)  # the robot's own pose does not replace it...
    np.testing.assert_allclose(clutch.command(), target)
    clutch.hold(robot)  # ...fed-back poses do
    np.testing.assert_allclose(clutch.command(), robot)


@pytest.mark.parametrize("rate_hz", [5.0, 15.0, 60.0, 500.0])
def test_decimator_reproduces_the_paper_rates_from_a_jittery_1khz_stream(rate_hz):
    t = np.cumsum(RNG.uniform(0.0008, 0.0012, 20_000))  # ~1 kHz with +-20 % jitter, 20 s
    decimate = Decimator(rate_hz)
    passed = t[[decimate(float(ti)) for ti in t]]
    achieved = (len(passed) - 1) / (passed[-1] - passed[0])
    assert achieved == pytest.approx(rate_hz, rel=0.01)
    assert np.max(np.diff(passed)) < 1.0 / rate_hz + 0.0013  # never more than one sample late


def test_decimator_passes_everything_without_rate_and_rejects_bad_rates():
    decimate = Decimator(None)
    assert all(decimate(t) for t in [0.0, 0.0, 0.001])
    with pytest.raises(ValueError, match="positive number of Hz"):
        Decimator(0.0)


def test_usb_latency_timer_read_from_sysfs(tmp_path):
    device = tmp_path / "sys" / "ttyUSB3"
    device.mkdir(parents=True)
    (device / "latency_timer").write_text("16\n")
    link = tmp_path / "by-id-leader"
    link.symlink_to(tmp_path / "dev" / "ttyUSB3")
    assert usb_latency_timer_ms(str(link), sysfs_root=tmp_path / "sys") == 16
    assert usb_latency_timer_ms("/dev/ttyACM0", sysfs_root=tmp_path / "sys") is None
