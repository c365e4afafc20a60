"""ControlLoop.tick and RealTimeRunner: NaN handling, reference faults, force stop, servoL,
telemetry files, allocation-free ticks, and failures surfacing in the caller's thread (and, with
the loop in its own process, in the caller's process)."""

import os
import threading
import time
import tracemalloc

import numpy as np
import pytest

from lerobot_ff.control import (
    AdmittanceController,
    ControlLoop,
    ControlLoopError,
    DriverError,
    Limit,
    PlantDriver,
    RealTimeRunner,
    SafetyLayer,
    SafetyLimits,
    SafetyStop,
    TelemetryLog,
    VelocityPlant,
    WrenchConditioner,
)
from lerobot_ff.control.process import ControlProcess, Hosted, LoopClient, RunnerClient
from lerobot_ff.trajectory.reference import make_reference
from tests.helpers.robots import wait_for

HOME = np.array([0.4, 0.0, 0.3, 0.0, 3.0, 0.0])
TELEMETRY_KEYS = {"t", "x_d", "xd_d", "xdd_d", "x", "xd", "wrench", "command", "limit_flags", "gripper_d"}


class Gripper:
    def __init__(self):
        self.moves, self._position = [], 0.0

    def connect(self):
        pass

    def disconnect(self):
        pass

    def move(self, position):
        self.moves.append(position)
        self._position = position

    def position(self):
        return self._position


def make_loop(mode="finite_difference", wrench=None, limits=None, driver=None, **kwargs):
    driver = driver or PlantDriver(VelocityPlant(pose=HOME, external_wrench=wrench))
    loop = ControlLoop(
        driver,
        make_reference(mode, period_s=0.04),
        AdmittanceController(stiffness=(500.0, 30.0), mass=(4.0, 0.05)),
        SafetyLayer(limits or SafetyLimits(stale_timeout_s=1.0)),
        TelemetryLog(chunk_rows=256),
        **kwargs,
    )
    loop.reset()
    return loop, driver


def step_target(loop, offset, ticks=20):
    loop.update_reference(loop.driver.now(), HOME + offset)
    loop.run_ticks(ticks)


def test_tracks_targets_and_logs_every_tick(tmp_path):
    loop, driver = make_loop()
    for k in range(1, 40):
        step_target(loop, np.array([0.002 * k, 0, 0, 0, 0, 0]))
    assert driver.plant.pose[0] == pytest.approx(HOME[0] + 0.078, abs=3e-3)
    assert len(loop.telemetry) == 39 * 20  # more than 3 chunks of 256
    path = loop.telemetry.save(tmp_path / "meta" / "ff_telemetry" / "episode_000000.npz", t0=0.5)
    with np.load(path) as data:
        assert set(data.files) == TELEMETRY_KEYS
        assert data["x_d"].shape == (780, 6) and data["limit_flags"].dtype == np.int64
        np.testing.assert_allclose(data["t"][:2], [0.0 - 0.5, 0.002 - 0.5])
        np.testing.assert_allclose(np.diff(data["t"]), 0.002)
        assert data["command"][:, 0].max() > 0.0


def test_nan_state_rejects_the_command_and_holds():
    loop, driver = make_loop()
    step_target(loop, np.array([0.05, 0, 0, 0, 0, 0]), ticks=30)  # moving
    moving = loop._previous[0]
    assert moving > 0.01
    plant = driver.plant
    plant.external_wrench = lambda pose: np.array([np.nan, 0, 0, 0, 0, 0])
    result = loop.run_ticks(1)
    assert result.limit_flags & Limit.NONFINITE
    assert 0 <= result.command[0] < moving  # decelerating, never NaN
    loop.run_ticks(200)
    assert np.all(np.isfinite(plant.pose)) and np.all(loop._previous == 0.0)  # at rest
    plant.external_wrench = None
    loop.run_ticks(1)
    assert not loop.safety.flags & Limit.NONFINITE


def test_snapshot_holds_the_ticks_conditioned_wrench_and_reference_pose():
    """What the tick logged is what the snapshot says: the wrench the law got and x_d; a tick whose
    inputs are not finite has no conditioned wrench (NaN), never a stale or zero one."""
    loop, driver = make_loop(wrench=lambda pose: np.array([0.0, 0.0, 6.0, 0.0, 0.0, 0.0]))
    before = loop.snapshot()
    np.testing.assert_array_equal(before.reference_pose, HOME)  # at rest where it was reset
    np.testing.assert_array_equal(before.wrench, np.zeros(6))
    step_target(loop, np.array([0.01, 0, 0, 0, 0, 0]), ticks=30)
    logged, snapshot = loop.telemetry.arrays(), loop.snapshot()
    np.testing.assert_array_equal(snapshot.wrench, logged["wrench"][-1])
    np.testing.assert_array_equal(snapshot.reference_pose, logged["x_d"][-1])
    np.testing.assert_array_equal(snapshot.tcp_pose, logged["x"][-1])
    assert snapshot.wrench[2] == 6.0 and snapshot.reference_pose[0] > HOME[0]
    driver.plant.external_wrench = lambda pose: np.array([np.nan, 0, 0, 0, 0, 0])
    loop.run_ticks(1)
    assert np.isnan(loop.snapshot().wrench).all()


def test_reference_that_cannot_be_sampled_rests_instead_of_raising():
    loop, driver = make_loop("spline")
    for _ in range(30):  # 30 control points pushed at once: the spline outruns the clock
        loop.reference.update(driver.now(), HOME)
    result = loop.run_ticks(1)
    assert result.limit_flags & Limit.REFERENCE
    assert np.all(result.command == 0.0)


def test_force_threshold_stops_the_robot_and_raises():
    loop, driver = make_loop(limits=SafetyLimits(force_threshold_n=30.0, stale_timeout_s=None))
    loop.run_ticks(5)
    driver.plant.external_wrench = lambda pose: np.array([0, 0, -45.0, 0, 0, 0])
    with pytest.raises(SafetyStop, match="45.0 N exceeds force_threshold_n = 30.0 N"):
        loop.run_ticks(5)
    assert loop.telemetry.arrays()["limit_flags"][-1] & Limit.FORCE
    assert np.all(driver.plant.twist_command == 0.0)


# ur_ff's default conditioning: 2 N / 0.2 N m dead band and a 20 Hz low-pass (UrFfConfig).
ROBOT_CONDITIONING = {"deadband": (2.0, 0.2), "cutoff_hz": 20.0}


@pytest.mark.parametrize(
    "wrench, ticks, message",
    [
        ([0, 0, -121.9, 0, 0, 0], 1000, "external force 121.9 N exceeds force_threshold_n = 120.0 N"),
        ([0, 0, 0, 0, 20.1, 0], 1000, "external torque 20.10 N m exceeds torque_threshold_nm = 20.0 N m"),
        ([300.0, 0, 0, 0, 0, 0], 2, "external force 300.0 N exceeds"),  # a 4 ms spike
        ([0, -200.0, 0, 0, 0, 0], 1000, "external force 200.0 N exceeds"),  # a step
    ],
    ids=["steady 121.9 N", "steady 20.1 N m", "300 N for 4 ms", "200 N step"],
)
def test_force_thresholds_act_on_the_measured_unfiltered_wrench(wrench, ticks, message):
    """The stop looks at the bias-compensated wrench before low-pass and dead band (the first sample
    above the threshold stops, no debounce) and names the measured value; the admittance law (and the
    telemetry) keep the filtered wrench."""
    conditioner = WrenchConditioner(**ROBOT_CONDITIONING)
    loop, driver = make_loop(limits=SafetyLimits(stale_timeout_s=None), conditioner=conditioner)
    loop.run_ticks(5)
    driver.plant.external_wrench = lambda pose: np.array(wrench)
    with pytest.raises(SafetyStop, match=message):
        loop.run_ticks(ticks)
    log = loop.telemetry.arrays()
    assert log["limit_flags"][-1] & Limit.FORCE and len(log["t"]) == 6  # the first tick that saw it
    assert np.abs(log["wrench"][-1]).max() < 0.25 * np.abs(wrench).max()  # what the law used: filtered
    assert np.all(driver.plant.twist_command == 0.0)


def test_force_threshold_ignores_the_bias_and_what_is_below_it():
    bias = np.array([40.0, 0.0, 90.0, 0.0, 0.0, 0.0])  # 98 N of sensor offset, zeroed at reset
    loop, driver = make_loop(
        limits=SafetyLimits(stale_timeout_s=None),
        conditioner=WrenchConditioner(bias_samples=5, **ROBOT_CONDITIONING),
        wrench=lambda pose: bias,
    )
    loop.run_ticks(5)  # bias estimation
    driver.plant.external_wrench = lambda pose: bias + [0.0, 0.0, -119.0, 0.0, 0.0, 19.9]
    loop.run_ticks(500)  # 119 N and 19.9 N m beyond the bias: below both thresholds
    assert not loop.safety.counts["FORCE"]


def test_stale_reference_brings_the_robot_to_rest():
    loop, driver = make_loop(limits=SafetyLimits(stale_timeout_s=0.1))
    for k in range(10):
        step_target(loop, np.array([0.004 * k, 0, 0, 0, 0, 0]))
    assert abs(loop._previous[0]) > 0.01
    last = loop.reference.last_update_time
    loop.run_ticks(200)
    log = loop.telemetry.arrays()
    stale = (log["limit_flags"] & Limit.STALE) != 0
    assert not stale[log["t"] <= last + 0.1].any() and stale[log["t"] > last + 0.1 + 0.002].all()
    assert np.all(log["command"][-1] == 0.0)


def test_servol_commands_the_integrated_pose():
    loop, driver = make_loop(command_interface="servol")
    for k in range(1, 20):
        step_target(loop, np.array([0.0, 0.003 * k, 0, 0, 0, 0]))
    assert driver.plant.pose[1] == pytest.approx(0.057, abs=4e-3)
    # the commanded pose is the previous one advanced by the (limited) twist: steps bounded per tick
    assert np.max(np.abs(np.diff(loop.telemetry.arrays()["command"], axis=0))) < 0.01


def test_gripper_commanded_once_per_change():
    gripper = Gripper()
    loop, _ = make_loop(gripper=gripper)
    loop.set_gripper(1.7)
    loop.run_ticks(3)
    loop.set_gripper(0.25)
    loop.run_ticks(3)
    assert gripper.moves == [1.0, 0.25]
    assert loop.gripper_position == 0.25
    assert loop.telemetry.arrays()["gripper_d"][-1] == 0.25


def test_ticks_do_not_accumulate_memory():
    """Preallocated buffers: after a warm-up (allocator free lists filled), thousands of ticks
    leave no memory behind in lerobot_ff (a per-tick append or copy would grow linearly)."""
    loop, driver = make_loop("spline")
    loop.telemetry = TelemetryLog(chunk_rows=8000)

    def run(ticks):
        for k in range(ticks):
            if k % 20 == 0:
                loop.update_reference(driver.now(), HOME)
            loop.tick(driver.now())
            driver.wait_period(driver.init_period())

    tracemalloc.start()
    run(1000)
    before = tracemalloc.take_snapshot()
    run(4000)
    after = tracemalloc.take_snapshot()
    tracemalloc.stop()
    grown = sum(stat.size_diff for stat in after.compare_to(before, "filename") if "lerobot_ff" in str(stat))
    assert grown < 2048  # bytes over 4000 ticks


class FailingDriver(PlantDriver):
    def __init__(self, fail_after):
        super().__init__(VelocityPlant(pose=HOME), realtime=True)
        self.fail_after, self.stops = fail_after, 0

    def command_twist(self, twist, acceleration, dt):
        if self.commands >= self.fail_after:
            raise DriverError("the UR refused speedL (it returned False); safety mode 3 (protective stop)")
        super().command_twist(twist, acceleration, dt)

    def stop(self):
        self.stops += 1
        super().stop()


def test_runner_failure_stops_robot_and_reraises_in_caller():
    driver = FailingDriver(fail_after=100)
    loop, _ = make_loop(driver=driver)
    failed = threading.Event()
    runner = RealTimeRunner(loop, on_failure=lambda exc: failed.set())
    runner.start()
    assert failed.wait(5.0)
    with pytest.raises(ControlLoopError, match="protective stop") as info:
        runner.check()
    assert isinstance(info.value.__cause__, DriverError)
    assert driver.stops == 1 and not runner.running
    assert len(loop.telemetry) == 100
    runner.stop()


def test_runner_timing_stats():
    driver = PlantDriver(VelocityPlant(pose=HOME), realtime=True)
    loop, _ = make_loop(driver=driver)
    runner = RealTimeRunner(loop)
    began = time.perf_counter()
    runner.start()
    deadline = threading.Event()
    deadline.wait(0.5)
    runner.stop()
    elapsed = time.perf_counter() - began
    runner.check()
    stats = runner.stats()
    # paced: no more ticks than periods of wall-clock time (how many fewer is the benchmark's)
    assert 0 < stats["ticks"] <= elapsed / loop.dt + 1
    assert stats["period_error_median_ms"] >= 0 and stats["late_ticks"] <= stats["ticks"]
    assert stats["compute_median_us"] > 0


def hosted_failing_loop() -> Hosted:
    """In the control process: a loop on a driver that refuses its 100th command, its runner started."""
    driver = FailingDriver(fail_after=100)
    loop, _ = make_loop(driver=driver)
    runner = RealTimeRunner(loop)
    runner.start()
    return Hosted({"loop": loop, "runner": runner, "driver": driver}, close=runner.stop)


def test_control_process_runs_the_loop_and_raises_its_failure_in_the_caller():
    process = ControlProcess(hosted_failing_loop)
    try:
        loop, runner = LoopClient(process), RunnerClient(process)
        assert process.pid != os.getpid() and loop.dt == pytest.approx(0.002)
        np.testing.assert_allclose(loop.snapshot().tcp_pose, HOME, atol=1e-9)
        wait_for(lambda: not runner.running)
        with pytest.raises(ControlLoopError, match="protective stop") as info:
            runner.check()  # the runner's own message, its cause attached
        assert isinstance(info.value.__cause__, DriverError)
        assert process.attribute("driver", "stops") == 1  # the child stopped the robot
        with pytest.raises(AttributeError, match="no_such_method"):
            process.call("loop", "no_such_method")  # a request's error is raised here
    finally:
        process.close()
    assert process.process.exitcode == 0 and not process.alive
    with pytest.raises(ControlLoopError, match="closed"):
        runner.check()
    process.close()  # idempotent


def refused_build() -> Hosted:
    raise DriverError("could not connect to the UR at 10.9.9.9")


def test_a_failed_build_is_raised_by_the_constructor():
    with pytest.raises(DriverError, match="could not connect to the UR at 10.9.9.9"):
        ControlProcess(refused_build)
