"""``lerobot-ff bench control``: cost of one control tick and jitter of the 500 Hz real-time loop.

Tick: ``ControlLoop.tick`` (driver read, reference sample, admittance law, safety layer, command,
telemetry) on the numpy velocity-loop plant (:class:`lerobot_ff.control.plant.PlantDriver`),
lock-step, for every reference mode, with one action per 1/30 s; only ``tick`` is timed.
Real time: :class:`RealTimeRunner` at 500 Hz on the same plant paced to the wall clock, spline
reference fed at 30 Hz from the main thread, for 10 s (quick: 1 s); the period error is
``|start-to-start period - 2 ms|``, measured with the control thread under SCHED_FIFO
(``priority`` :data:`PRIORITY`, how a UR control PC runs it; ur_rtde's ``rt_priority``) when the
OS grants it, and with normal scheduling; the headline uses SCHED_FIFO when granted. The tick
timing runs with normal scheduling: a busy SCHED_FIFO thread is throttled by the kernel (50 ms
per second by default). The machine may be shared with other work: timings are then pessimistic.
"""

from __future__ import annotations

import gc
import sys
import time

import numpy as np

from lerobot_ff.benchmarks.control_load import (
    ACTION_PERIOD_S,
    CONDITIONS,
    CONTROL_PROCESS_SUFFIX,
    make_loads,
)
from lerobot_ff.benchmarks.report import machine_info, write_report
from lerobot_ff.control import (
    AdmittanceController,
    ControlLoop,
    PlantDriver,
    RealTimeRunner,
    SafetyLayer,
    TelemetryLog,
    VelocityPlant,
)
from lerobot_ff.control.process import ControlProcess, DriverClient, Hosted, LoopClient, RunnerClient
from lerobot_ff.trajectory.reference import MODES, make_reference

PERIOD_S = 0.002
HOME = np.array([0.4, 0.1, 0.35, 0.0, 3.1, 0.2])
TARGETS = {"tick_median_us_max": 50.0, "tick_p99_us_max": 250.0, "period_error_p99_ms_max": 0.5}
# --load: under every load, p99 period error within 0.5 ms and no gap between commands over 2 periods
LOAD_TARGETS = {"load_period_error_p99_ms_max": 0.5, "load_command_gap_periods_max": 2.0}
LOAD_CAMERA_SIZE = (640, 480)  # px, width x height (quick: 64 x 48)
HEADLINE_MODE = "spline"
PRIORITY = 50  # SCHED_FIFO priority of the control thread, when permitted


def target_pose(t: float) -> np.ndarray:
    """A smooth 6-DoF motion (m, rad) the actions sample: 5 cm / 0.2 rad at 0.5 Hz."""
    pose = HOME.copy()
    pose[:3] += 0.05 * np.sin(np.pi * t + np.array([0.0, 1.0, 2.0]))
    pose[3:] += 0.2 * np.sin(np.pi * t + np.array([0.5, 1.5, 2.5]))
    return pose


class CommandClockDriver(PlantDriver):
    """The plant driver, noting the wall-clock time (s, ``perf_counter``) of every command it is sent."""

    def __init__(self, capacity: int, **kwargs):
        super().__init__(**kwargs)
        self.command_times = np.zeros(capacity)

    def command_twist(self, twist: np.ndarray, acceleration: float, dt: float) -> None:
        if self.commands < len(self.command_times):
            self.command_times[self.commands] = time.perf_counter()
        super().command_twist(twist, acceleration, dt)

    def longest_command_gap_s(self) -> float:
        """Longest wall-clock time (s) between two successive commands."""
        times = self.command_times[: min(self.commands, len(self.command_times))]
        return float(np.diff(times).max()) if len(times) > 1 else 0.0


def make_loop(mode: str, realtime: bool, capacity: int = 0) -> ControlLoop:
    driver = CommandClockDriver(
        capacity, plant=VelocityPlant(pose=HOME), period_s=PERIOD_S, realtime=realtime
    )
    loop = ControlLoop(
        driver,
        make_reference(mode, period_s=ACTION_PERIOD_S, interpolation="linear"),
        AdmittanceController(stiffness=(800.0, 40.0), mass=(4.0, 0.08)),
        SafetyLayer(),
        TelemetryLog(max_rows=16384),
    )
    loop.reset()
    return loop


def time_ticks(mode: str, ticks: int) -> dict:
    """Per-tick compute time of ``tick`` (us) in lock-step, actions every 1/30 s."""
    loop = make_loop(mode, realtime=False)
    driver = loop.driver
    durations = np.empty(ticks)
    next_action = 0.0
    clock = time.perf_counter
    for k in range(ticks):
        now = driver.now()
        if now >= next_action:
            loop.update_reference(now, target_pose(now))
            next_action += ACTION_PERIOD_S
        start = driver.init_period()
        began = clock()
        loop.tick(now)
        durations[k] = clock() - began
        driver.wait_period(start)
    us = durations * 1e6
    return {
        "mode": mode,
        "ticks": ticks,
        "median_us": float(np.median(us)),
        "p99_us": float(np.percentile(us, 99)),
        "max_us": float(us.max()),
        "limit_counts": dict(loop.safety.counts),
    }


def real_time(duration_s: float, priority: int | None, load=None, control_process: bool = False) -> dict:
    """Run the control thread for duration_s s while the main thread sends 30 Hz actions (and runs
    ``load``'s main-thread work before each; its own threads run meanwhile). With
    ``control_process`` the loop and its thread run in their own process (:class:`ControlProcess`)
    and the actions go through its client."""
    history = int(duration_s / PERIOD_S) + 1000
    started = time.perf_counter()
    if control_process:
        serve_priority = None if priority is None else priority - 1  # as ur_ff's control process
        process = ControlProcess(lambda: _hosted_loop(history, priority), serve_priority=serve_priority)
        loop, runner, driver = LoopClient(process), RunnerClient(process), DriverClient(process)
    else:
        loop = make_loop(HEADLINE_MODE, realtime=True, capacity=history)
        runner = RealTimeRunner(loop, history=history, priority=priority)
        driver = loop.driver
    if load is not None:
        load.start()
    if not control_process:
        runner.start()
    start = time.perf_counter()
    next_action = start
    try:
        while (now := time.perf_counter()) < start + duration_s:
            if load is not None:
                load.frame()
            t = driver.now()
            loop.update_reference(t, target_pose(t))
            next_action += ACTION_PERIOD_S
            time.sleep(max(0.0, next_action - time.perf_counter()))
    finally:
        runner.stop()
        thread_s = time.perf_counter() - started
        load_counts = load.stop() if load is not None else {}
    try:
        runner.check()
        stats = runner.stats()
        stats["sched_fifo"] = runner.realtime_scheduling
        stats["longest_command_gap_ms"] = (
            driver.call("longest_command_gap_s") if control_process else driver.longest_command_gap_s()
        ) * 1e3
    finally:
        if control_process:
            process.close()
    stats["duration_s"] = now - start
    stats["thread_s"] = thread_s  # from start() to the end of stop(): no more periods than this
    stats["control_process"] = control_process
    stats["load"] = load_counts
    return stats


def _hosted_loop(history: int, priority: int | None) -> Hosted:
    """In the control process: the headline loop and its runner, started."""
    loop = make_loop(HEADLINE_MODE, realtime=True, capacity=history)
    runner = RealTimeRunner(loop, history=history, priority=priority)
    runner.start()
    return Hosted({"loop": loop, "runner": runner, "driver": loop.driver}, close=runner.stop)


def print_table(rows: list[dict], rt: dict[str, dict], passed: dict) -> None:
    print(f"{'mode':>18} {'median us':>10} {'p99 us':>8} {'max us':>8}")
    for row in rows:
        print(f"{row['mode']:>18} {row['median_us']:>10.1f} {row['p99_us']:>8.1f} {row['max_us']:>8.0f}")
    for scheduling, stats in rt.items():
        print(
            f"real time ({scheduling}) {stats['duration_s']:.1f} s at {1 / PERIOD_S:.0f} Hz: {stats['ticks']} ticks, "
            f"{stats['overruns']} overruns, period error median {stats['period_error_median_ms']:.3f} ms, "
            f"p99 {stats['period_error_p99_ms']:.3f} ms, max {stats['period_error_max_ms']:.2f} ms"
        )
    for target, ok in passed.items():
        print(f"target {target}: {'pass' if ok else 'FAIL'}")


def under_load(duration_s: float, priority: int | None, quick: bool) -> dict[str, dict]:
    """The real-time loop for duration_s s under each load of :data:`CONDITIONS` ("idle" first)."""
    camera_size = (64, 48) if quick else LOAD_CAMERA_SIZE
    runs = {}
    for name in CONDITIONS:
        load = make_loads(name, camera_size, quick)
        runs[name] = real_time(
            duration_s, priority, load, control_process=name.endswith(CONTROL_PROCESS_SUFFIX)
        )
        print_condition(name, runs[name])
    return runs


def print_condition(name: str, stats: dict) -> None:
    load = ", ".join(
        f"{key} {value:.3g}" for part in stats["load"].values() for key, value in part.items() if value
    )
    print(
        f"{name:>20}: {stats['ticks']} ticks, period error median {stats['period_error_median_ms']:.3f} ms, "
        f"p99 {stats['period_error_p99_ms']:.3f} ms, max {stats['period_error_max_ms']:.2f} ms, "
        f"{stats['late_ticks']} ticks > 1 period late, longest command gap {stats['longest_command_gap_ms']:.2f} ms"
        + (f" ({load})" if load else "")
    )


def load_metrics(runs: dict[str, dict]) -> tuple[dict, dict]:
    """Metrics and pass/fail of the --load runs. Three verdicts on the same targets: the worst
    in-process condition (the loop in a thread beside the loads), ``both_control_process`` (the
    loop in its own process, the loads beside its client) and ``ur_ff_default`` (whichever of the
    two a ``ur_ff`` on a real UR runs with its default ``control_process``); the other process is
    the comparison."""
    loaded = [stats for name, stats in runs.items() if name in ("policy", "cameras", "both")]
    worst_p99 = max(stats["period_error_p99_ms"] for stats in loaded)
    worst_gap_ms = max(stats["longest_command_gap_ms"] for stats in loaded)
    own = runs["both" + CONTROL_PROCESS_SUFFIX]
    default = (
        own if rtde_default_runs_control_process() else max(loaded, key=lambda s: s["longest_command_gap_ms"])
    )
    metrics = {
        "load_period_error_p99_ms": worst_p99,
        "load_longest_command_gap_ms": worst_gap_ms,
        "control_process_load_period_error_p99_ms": own["period_error_p99_ms"],
        "control_process_load_longest_command_gap_ms": own["longest_command_gap_ms"],
        "ur_ff_default_load_period_error_p99_ms": default["period_error_p99_ms"],
        "ur_ff_default_load_longest_command_gap_ms": default["longest_command_gap_ms"],
    }
    for name, stats in runs.items():
        for key in ("period_error_median_ms", "period_error_p99_ms", "period_error_max_ms", "late_ticks"):
            metrics[f"{name}_{key}"] = stats[key]
        metrics[f"{name}_longest_command_gap_ms"] = stats["longest_command_gap_ms"]
    gap_max_ms = LOAD_TARGETS["load_command_gap_periods_max"] * PERIOD_S * 1e3
    p99_max_ms = LOAD_TARGETS["load_period_error_p99_ms_max"]
    passed = {
        "load_period_error_p99_ms_max": worst_p99 <= p99_max_ms,
        "load_command_gap_periods_max": worst_gap_ms <= gap_max_ms,
        "control_process_load_period_error_p99_ms_max": own["period_error_p99_ms"] <= p99_max_ms,
        "control_process_load_command_gap_periods_max": own["longest_command_gap_ms"] <= gap_max_ms,
        "ur_ff_default_load_period_error_p99_ms_max": default["period_error_p99_ms"] <= p99_max_ms,
        "ur_ff_default_load_command_gap_periods_max": default["longest_command_gap_ms"] <= gap_max_ms,
    }
    return metrics, passed


def rtde_default_runs_control_process() -> bool:
    """Whether a ``ur_ff`` on a real UR (backend rtde, ``control_process`` at its default) runs its
    loop in its own process."""
    # LeRobot's robot config, imported only by --load (which imports torch for the policy anyway).
    from lerobot_ff.robots.ur_ff.config_ur_ff import UrFfConfig

    return UrFfConfig(backend="rtde").runs_control_process


def load_settings(quick: bool) -> dict:
    import torch

    return {
        "conditions": list(CONDITIONS),
        "policy": "ACT, random weights, CPU, pre-processor + predict_action_chunk back to back in its own thread"
        + (" (quick: the smallest ACT)" if quick else " (ResNet-18, dim_model 512, chunk 100)"),
        "cameras": "front + wrist from MuJoCo's renderer once per action period in the main thread",
        "both_other_process": "policy + cameras in a spawned child process (its own GIL), for comparison",
        "control_process": "*_control_process: the control loop and its thread in a forked child "
        "(lerobot_ff.control.process.ControlProcess, as ur_ff's control_process=True), the load and the "
        "30 Hz actions (through its client) in the benchmark's process",
        "ur_ff_default": "both" + CONTROL_PROCESS_SUFFIX
        if rtde_default_runs_control_process()
        else "the worst of policy, cameras, both",
        "camera_size": [64, 48] if quick else list(LOAD_CAMERA_SIZE),
        "torch_threads": torch.get_num_threads(),
    }


def main(output: str, quick: bool = False, load: bool = False) -> int:
    """Run the benchmark, print its table and write the JSON report to ``output``; with ``load``,
    also the real-time loop beside a policy and cameras (:mod:`lerobot_ff.benchmarks.control_load`)."""
    ticks = 2000 if quick else 20000
    realtime_s = 1.0 if quick else 10.0
    time_ticks(HEADLINE_MODE, 500)  # warm up
    gc.freeze()  # as RealTimeRunner does: no full collection of the heap inside the timed ticks
    rows = [time_ticks(mode, ticks) for mode in MODES]
    fifo = real_time(realtime_s, PRIORITY)
    rt_stats = {"fifo": fifo} if fifo["sched_fifo"] else {}
    rt_stats["normal"] = real_time(realtime_s, None)
    headline_scheduling = "fifo" if "fifo" in rt_stats else "normal"
    headline = next(row for row in rows if row["mode"] == HEADLINE_MODE)
    rt = rt_stats[headline_scheduling]
    metrics = {
        "tick_median_us": headline["median_us"],
        "tick_p99_us": headline["p99_us"],
        "period_error_p99_ms": rt["period_error_p99_ms"],
        "period_error_median_ms": rt["period_error_median_ms"],
        "period_error_max_ms": rt["period_error_max_ms"],
        "overruns": rt["overruns"],
        "realtime_ticks": rt["ticks"],
        "scheduling": headline_scheduling,
        "period_error_p99_ms_normal_scheduling": rt_stats["normal"]["period_error_p99_ms"],
    }
    passed = {
        "tick_median_us_max": metrics["tick_median_us"] <= TARGETS["tick_median_us_max"],
        "tick_p99_us_max": metrics["tick_p99_us"] <= TARGETS["tick_p99_us_max"],
        "period_error_p99_ms_max": metrics["period_error_p99_ms"] <= TARGETS["period_error_p99_ms_max"],
    }
    report = {
        "benchmark": "control",
        "quick": quick,
        "settings": {
            "period_s": PERIOD_S,
            "action_period_s": ACTION_PERIOD_S,
            "headline_mode": HEADLINE_MODE,
            "ticks_per_mode": ticks,
            "realtime_s": realtime_s,
            "sched_fifo_priority": PRIORITY,
            "plant": "lerobot_ff.control.plant.PlantDriver (numpy velocity-loop plant)",
            "python_switch_interval_s": sys.getswitchinterval(),
        },
        "note": "shared machine: other processes compete for the CPUs, so the timings are pessimistic",
        "machine": machine_info(),
        "tick": rows,
        "realtime": rt_stats,
        "metrics": metrics,
        "targets": TARGETS,
        "passed": passed,
    }
    print_table(rows, rt_stats, passed)
    if load:
        priority = PRIORITY if headline_scheduling == "fifo" else None
        print(f"under load ({headline_scheduling} scheduling, {realtime_s:.0f} s each):")
        report["load"] = under_load(realtime_s, priority, quick)
        extra_metrics, extra_passed = load_metrics(report["load"])
        metrics.update(extra_metrics)
        passed.update(extra_passed)
        report["targets"] = {**TARGETS, **LOAD_TARGETS}
        report["settings"]["load"] = load_settings(quick)
        for target, ok in extra_passed.items():
            print(f"target {target}: {'pass' if ok else 'FAIL'}")
    write_report(report, output)
    return 0
