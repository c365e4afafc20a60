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
from lerobot_ff.trajectory.reference import MODES, make_reference

PERIOD_S = 0.002
ACTION_PERIOD_S = 1 / 30
HOME = np.array([0.4, 0.1, 0.35, 0.0, 3.1, 0.2])
TARGETS = {"tick_median_us_max": 50.0, "tick_p99_us_max": 250.0, "period_error_p99_ms_max": 0.5}
HEADLINE_MODE = "spline"
PRIORITY = 50  # SCHED_FIFO priority of the control thread, when permitted


def target_pose(t: float) -> np.ndarray:
    """A smooth 6-DoF motion (m, rad) the actions sample: 5 cm / 0.2 rad at 0.5 Hz."""
    pose = HOME.copy()
    pose[:3] += 0.05 * np.sin(np.pi * t + np.array([0.0, 1.0, 2.0]))
    pose[3:] += 0.2 * np.sin(np.pi * t + np.array([0.5, 1.5, 2.5]))
    return pose


def make_loop(mode: str, realtime: bool) -> ControlLoop:
    driver = PlantDriver(VelocityPlant(pose=HOME), period_s=PERIOD_S, realtime=realtime)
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


def real_time(duration_s: float, priority: int | None) -> dict:
    """Run the control thread for duration_s s while the main thread sends 30 Hz actions."""
    loop = make_loop(HEADLINE_MODE, realtime=True)
    runner = RealTimeRunner(loop, history=int(duration_s / PERIOD_S) + 1000, priority=priority)
    started = time.perf_counter()
    runner.start()
    start = time.perf_counter()
    next_action = start
    while (now := time.perf_counter()) < start + duration_s:
        t = loop.driver.now()
        loop.update_reference(t, target_pose(t))
        next_action += ACTION_PERIOD_S
        time.sleep(max(0.0, next_action - time.perf_counter()))
    runner.stop()
    thread_s = time.perf_counter() - started
    runner.check()
    stats = runner.stats()
    stats["duration_s"] = now - start
    stats["thread_s"] = thread_s  # from start() to the end of stop(): no more periods than this
    stats["sched_fifo"] = runner.realtime_scheduling
    return stats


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


def main(output: str, quick: bool = False) -> int:
    """Run the benchmark, print its table and write the JSON report to ``output``."""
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
    write_report(report, output)
    return 0
