"""MujocoDriver against the driver and gripper contracts, in lock-step (and one real-time check)."""

from __future__ import annotations

import time

import numpy as np
import pytest

pytest.importorskip("mujoco")

from lerobot_ff.control.driver import Driver, DriverError, Gripper  # noqa: E402
from lerobot_ff.sim import scene  # noqa: E402
from lerobot_ff.sim.driver import MujocoDriver  # noqa: E402
from lerobot_ff.sim.headless import mujoco  # noqa: E402
from tests.helpers.sim import advance  # noqa: E402


def test_implements_the_driver_and_gripper_protocols(driver):
    assert isinstance(driver, Driver)
    assert isinstance(driver.gripper, Gripper)
    assert driver.wrench_frame == "base"


def test_commands_before_connect_are_refused():
    d = MujocoDriver(camera_size=None)
    with pytest.raises(DriverError, match="not connected"):
        d.read_state()
    with pytest.raises(DriverError, match="not connected"):
        d.command_twist(np.zeros(6), 1.0, 0.002)


def test_home_pose_and_tcp_offset(driver):
    state = driver.read_state()
    np.testing.assert_allclose(state.joint_positions, scene.HOME_JOINT_POSITIONS, atol=1e-9)
    np.testing.assert_allclose(driver.default_tcp_offset, [0, 0, 0.1575, 0, 0, 0])
    # tool pointing down: the TCP is 0.1575 m below the flange
    flange = driver.data.site_xpos[driver.model.site("flange").id]
    np.testing.assert_allclose(state.tcp_pose[:3], flange - [0, 0, 0.1575], atol=1e-9)
    np.testing.assert_allclose(np.abs(state.tcp_pose[3:]), [np.pi, 0, 0], atol=1e-9)


def test_lock_step_advances_simulated_time_by_the_period():
    d = MujocoDriver(period_s=0.004, camera_size=None)
    d.connect()
    assert d.substeps == 2 and d.model.opt.timestep == pytest.approx(0.002)
    start = d.now()
    advance(d, 0.04)
    assert d.now() - start == pytest.approx(0.04)
    assert d.read_state().t == pytest.approx(d.now())
    d.disconnect()


def test_constant_twist_moves_the_tcp_at_that_twist(driver):
    twist = np.array([0.10, -0.05, 0.08, 0.0, 0.0, 0.3])  # m/s, rad/s
    driver.command_twist(twist, acceleration=2.0, dt=driver.period_s)
    advance(driver, 0.2)  # ramp (0.07 s at 2 m/s^2 for 0.14 m/s) and settle
    start = driver.read_state()
    advance(driver, 0.5)
    end = driver.read_state()
    np.testing.assert_allclose(end.tcp_twist, twist, atol=2e-3)
    np.testing.assert_allclose(end.tcp_pose[:3] - start.tcp_pose[:3], 0.5 * twist[:3], atol=1e-3)
    assert end.t - start.t == pytest.approx(0.5)


def test_twist_is_ramped_with_the_commanded_acceleration(driver):
    driver.command_twist(np.array([0.2, 0, 0, 0, 0, 0]), acceleration=0.5, dt=driver.period_s)
    advance(driver, 0.2)
    speed = driver.read_state().tcp_twist[0]
    assert speed == pytest.approx(0.5 * 0.2, abs=0.01)  # still ramping, not at 0.2 m/s


def test_stop_brings_the_tcp_to_rest(driver):
    driver.command_twist(np.array([0.2, 0, 0, 0, 0, 0]), acceleration=5.0, dt=driver.period_s)
    advance(driver, 0.2)
    driver.stop()
    advance(driver, 0.15)  # 0.2 m/s at 10 m/s^2 takes 0.02 s, then the servos settle
    assert np.linalg.norm(driver.read_state().tcp_twist) < 3e-3


def test_servo_pose_reaches_the_target(driver):
    target = driver.read_state().tcp_pose + np.array([0.05, 0.03, -0.04, 0.0, 0.0, 0.0])
    target[3:] = [np.pi * np.cos(0.2), np.pi * np.sin(0.2), 0.0]  # tool down, tilted 0.2 rad
    for _ in range(500):
        driver.command_pose(target, driver.period_s, lookahead_time=0.05, gain=300)
        driver.wait_period(driver.init_period())
    pose = driver.read_state().tcp_pose
    np.testing.assert_allclose(pose[:3], target[:3], atol=5e-4)
    assert np.linalg.norm(np.abs(pose[3:]) - np.abs(target[3:])) < 2e-3


def test_refused_command_names_the_problem_and_keeps_the_previous_one(driver):
    twist = np.array([0.05, 0, 0, 0, 0, 0])
    driver.command_twist(twist, acceleration=1.0, dt=driver.period_s)
    with pytest.raises(DriverError, match="twist must be 6 finite numbers"):
        driver.command_twist(np.array([np.nan, 0, 0, 0, 0, 0]), acceleration=1.0, dt=driver.period_s)
    with pytest.raises(DriverError, match="acceleration must be a positive"):
        driver.command_twist(np.zeros(6), acceleration=-1.0, dt=driver.period_s)
    with pytest.raises(DriverError, match="gain must be a positive"):
        driver.command_pose(np.zeros(6), driver.period_s, lookahead_time=0.1, gain=0.0)
    advance(driver, 0.3)
    np.testing.assert_allclose(driver.read_state().tcp_twist, twist, atol=1e-3)


def test_wrench_is_the_push_of_the_environment_in_the_base_frame(driver):
    state = driver.read_state()
    np.testing.assert_allclose(state.wrench, 0, atol=1e-6)  # the tool's weight is compensated
    gripper = driver.model.body("gripper").id
    push = np.array([10.0, -4.0, 6.0])  # N, at the gripper's centre of mass
    driver.data.xfrc_applied[gripper, :3] = push
    advance(driver, 0.3)
    state = driver.read_state()
    lever = driver.data.xipos[gripper] - state.tcp_pose[:3]
    np.testing.assert_allclose(state.wrench[:3], push, atol=0.05)
    np.testing.assert_allclose(state.wrench[3:], np.cross(lever, push), atol=0.01)


def test_zero_wrench_removes_the_current_reading(driver):
    gripper = driver.model.body("gripper").id
    driver.data.xfrc_applied[gripper, :3] = [0.0, 0.0, -5.0]
    advance(driver, 0.3)
    driver.zero_wrench()
    np.testing.assert_allclose(driver.read_state().wrench, 0, atol=1e-9)
    driver.data.xfrc_applied[gripper, :3] = 0.0
    advance(driver, 0.3)
    np.testing.assert_allclose(driver.read_state().wrench[:3], [0, 0, 5.0], atol=0.05)


def test_set_tcp_moves_the_reported_pose_along_the_tool_axis(driver):
    before = driver.read_state().tcp_pose
    driver.set_tcp(np.array([0.0, 0.0, 0.2, 0.0, 0.0, 0.0]))
    after = driver.read_state().tcp_pose
    np.testing.assert_allclose(after[:3] - before[:3], [0, 0, -0.0425], atol=1e-9)  # tool points down
    with pytest.raises(DriverError, match="tcp_offset must be 6 finite numbers"):
        driver.set_tcp(np.zeros(3))
    np.testing.assert_allclose(driver.tcp_offset, [0, 0, 0.2, 0, 0, 0])


def test_set_payload_is_stored_and_checked(driver):
    driver.set_payload(1.2, np.array([0, 0, 0.05]))
    assert driver.payload[0] == 1.2
    with pytest.raises(DriverError, match="mass_kg"):
        driver.set_payload(-1.0, np.zeros(3))


def test_gripper_moves_clips_and_refuses_nan(driver):
    gripper = driver.gripper
    assert gripper.position() == pytest.approx(0.0, abs=1e-3)
    gripper.move(5.0)  # clipped to closed
    advance(driver, 1.0)
    assert gripper.position() > 0.95
    gripper.move(0.0)
    advance(driver, 1.0)
    assert gripper.position() < 0.05
    with pytest.raises(DriverError, match="gripper position"):
        gripper.move(float("nan"))


def test_reset_scene_randomises_the_cube_and_the_cone_from_the_seed(driver):
    driver.reset_scene(3)
    first, first_aim = driver.cube_pose(), driver.cone_direction
    driver.command_twist(np.array([0.1, 0, 0, 0, 0, 0]), 1.0, driver.period_s)
    advance(driver, 0.2)
    t_before = driver.now()
    driver.aim_cone(first_aim + 1.0)
    driver.reset_scene(3)
    np.testing.assert_allclose(driver.cube_pose(), first)
    assert driver.cone_direction == first_aim
    assert driver.now() == t_before  # simulated time never goes back
    np.testing.assert_allclose(driver.read_state().joint_positions, scene.HOME_JOINT_POSITIONS)
    driver.reset_scene(4)
    second = driver.cube_pose()
    assert np.linalg.norm(second[:2] - first[:2]) > 1e-3
    assert driver.cone_direction != first_aim
    for pose in (first, second):
        assert scene.CUBE_START_X[0] <= pose[0] <= scene.CUBE_START_X[1]
        assert scene.CUBE_START_Y[0] <= pose[1] <= scene.CUBE_START_Y[1]
    assert driver.task_state()["trial_time_s"] == 0.0
    assert driver.task_state()["insertions"] == 0


def test_render_front_and_wrist():
    d = MujocoDriver(camera_size=(160, 120))
    d.connect()
    try:
        for camera in ("front", "wrist"):
            image = d.render(camera)
            assert image.shape == (120, 160, 3) and image.dtype == np.uint8
            assert image.std() > 5  # a scene, not a blank frame
        assert d.render("front", size=(64, 48)).shape == (48, 64, 3)
        with pytest.raises(ValueError, match="unknown camera"):
            d.render("top")
    finally:
        d.disconnect()


def test_cameras_render_together_from_any_thread_and_release_their_threads():
    """render_all gives each camera the image render gives it alone (same instant, same size), from
    the main thread or another one, and close ends every renderer's thread."""
    import threading

    d = MujocoDriver(camera_size=(160, 120))
    d.connect()
    try:
        advance(d, 0.05)
        alone = {camera: d.render(camera) for camera in ("front", "wrist")}
        together = d.render_all({"front": None, "wrist": (160, 120)})
        assert together.keys() == alone.keys()
        for camera, image in alone.items():
            np.testing.assert_array_equal(together[camera], image)
        assert not np.array_equal(together["front"], together["wrist"])  # two views, not one twice
        from_elsewhere = {}
        worker = threading.Thread(target=lambda: from_elsewhere.update(d.render_all({"front": None})))
        worker.start()
        worker.join()
        np.testing.assert_array_equal(from_elsewhere["front"], alone["front"])
        assert any(t.name.startswith("render-") for t in threading.enumerate())
    finally:
        d.disconnect()
    assert not any(t.name.startswith("render-") for t in threading.enumerate())


def test_each_renderer_draws_into_a_buffer_of_its_own_image_size():
    """A 320 x 240 camera does not clear and read a 640 x 480 buffer (the scene's offwidth x
    offheight), a size beyond the scene's renders too, and the model keeps its own settings."""
    from lerobot_ff.sim.cameras import CameraRenderer

    d = MujocoDriver(camera_size=(320, 240))
    d.connect()
    try:
        scene_buffer = (d.model.vis.global_.offwidth, d.model.vis.global_.offheight)
        assert scene_buffer == (640, 480)
        assert d.render("wrist", size=(800, 600)).shape == (600, 800, 3)
        d.render("front")
        for (camera, width, height), renderer in d.cameras._renderers.items():
            context = renderer._renderer._mjr_context
            assert (context.offWidth, context.offHeight) == (width, height), camera
        assert (d.model.vis.global_.offwidth, d.model.vis.global_.offheight) == scene_buffer
        with pytest.raises(ValueError, match="smaller than the image"):
            CameraRenderer(d.model, "front", (320, 240), buffer_size=(320, 200))
    finally:
        d.disconnect()


def test_the_coarse_tessellation_keeps_the_cube_readable_in_both_cameras():
    """Cheap rendering (TESSELLATION) must not cost the task's content: the red cube is seen by the
    front and the wrist camera at 320 x 240, and the renderer really uses the coarse settings."""
    from lerobot_ff.sim.cameras import TESSELLATION

    d = MujocoDriver(camera_size=(320, 240))
    d.connect()
    try:
        for camera, least_pixels in (("front", 10), ("wrist", 100)):
            image = d.render(camera).astype(int)
            red = (image[..., 0] > 120) & (image[..., 1] < 60) & (image[..., 2] < 60)
            assert red.sum() >= least_pixels, f"{camera}: {red.sum()} cube pixels"
        quality = d.model.vis.quality
        assert {name: getattr(quality, name) for name in TESSELLATION} == TESSELLATION
    finally:
        d.disconnect()


def test_real_time_paces_to_the_wall_clock():
    d = MujocoDriver(realtime=True, camera_size=None)
    d.connect()
    periods = 100
    start = time.perf_counter()
    advance(d, periods * d.period_s)
    assert time.perf_counter() - start >= periods * d.period_s
    assert d.now() == pytest.approx(periods * d.period_s)
    d.disconnect()


def test_period_hooks_run_after_each_period_with_the_new_time(driver):
    times = []
    driver.period_hooks.append(times.append)
    advance(driver, 0.01)
    np.testing.assert_allclose(times, driver.period_s * np.arange(1, 6) + times[0] - driver.period_s)
    assert times[-1] == pytest.approx(driver.now())


class FakeWallClock:
    """The driver's wall clock (``time.perf_counter``) and ``wait_until``: waiting jumps the clock to
    the deadline, a stall moves it on by the stall; nothing really sleeps."""

    def __init__(self):
        self.now = 1000.0  # s

    def perf_counter(self) -> float:
        return self.now

    def wait_until(self, deadline: float) -> None:
        self.now = max(self.now, deadline)


def test_real_time_catches_up_a_late_period(monkeypatch):
    """A period that overruns (here a 20 ms stall in a period hook) is made up by the next ones:
    simulated time stays on the wall clock instead of drifting behind it. The wall clock is the
    fake's, so the check is exact and no machine load can move it."""
    import lerobot_ff.sim.driver as sim_driver

    clock = FakeWallClock()
    monkeypatch.setattr(sim_driver, "time", clock)
    monkeypatch.setattr(sim_driver, "wait_until", clock.wait_until)
    d = MujocoDriver(realtime=True, camera_size=None)
    d.connect()
    stalled = []

    def stall_once(t: float) -> None:
        if not stalled:
            stalled.append(t)
            clock.now += 0.02

    d.period_hooks.append(stall_once)
    periods = 100
    start = clock.now
    advance(d, periods * d.period_s)
    d.disconnect()
    assert stalled
    assert clock.now - start == pytest.approx(periods * d.period_s)  # not 0.2 s + 20 ms: caught up
    assert d.now() == pytest.approx(periods * d.period_s)


def test_inverse_kinematics_reaches_a_pose_and_leaves_the_simulation_alone(driver):
    home = driver.read_state()
    q_home, jacobian = driver.solve_pose(home.tcp_pose)
    np.testing.assert_allclose(q_home, scene.HOME_JOINT_POSITIONS, atol=1e-3)
    assert jacobian.shape == (6, 6) and np.linalg.matrix_rank(jacobian) == 6
    target = home.tcp_pose + [0.10, -0.05, -0.08, 0.0, 0.0, 0.0]
    q, _ = driver.solve_pose(target)
    check = mujoco.MjData(driver.model)
    check.qpos[:6] = q
    mujoco.mj_kinematics(driver.model, check)
    np.testing.assert_allclose(check.site_xpos[driver.model.site("tcp").id], target[:3], atol=2e-4)
    np.testing.assert_allclose(driver.data.qpos[:6], home.joint_positions)  # untouched
    np.testing.assert_allclose(driver.read_state().tcp_pose, home.tcp_pose)
    assert driver.solve_pose(np.concatenate([[0.0, 1.2, 0.3], home.tcp_pose[3:]])) is None  # beyond 0.85 m
