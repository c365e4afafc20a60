"""``lerobot-ff bench sim``: how much faster than real time the lock-step MuJoCo simulation runs.

What runs is the whole task as an experiment runs it: the ``ur_ff`` robot on the MuJoCo backend
in lock-step (each ``send_action`` advances one action period of 500 Hz control ticks: reference,
admittance law, safety layer, differential IK, physics), driven by the ``ff_scripted`` operator
at 30 Hz in finite-difference mode, trial after trial (the scene is reset after each success).
Once with cameras off, then with the front and wrist cameras rendered at 30 frames per second
of simulated time (``get_observation``) at 640 x 480 and at 320 x 240. The real-time factor is
simulated time over wall-clock time; the ``_cpu`` variants divide by this process's CPU time
instead (all its threads, the software renderer's included), which other processes on a shared
machine do not inflate. A driver-only run (``MujocoDriver`` alone: read the state, command a
5 cm/s twist, step the physics, as the control loop calls it) is the baseline: its real-time
factor per CPU second of its thread (target >= 10x); the lock-step stack's cost over it per control
period (``lockstep_over_driver``; also over the driver at rest, no command, how the ratio was
first measured), from alternating blocks of the stack and the driver (:func:`stack_vs_driver`);
and the cameras' render time per observation against the physics of one frame period timed
before each observation (``render_over_physics``), and against the whole lock-step simulation of
a frame period without cameras (``render_over_lockstep``). The cameras of an observation render in
parallel; its baselines, the same two cameras rendered one after the other and the two rendered
together into buffers of the scene's ``offwidth`` x ``offheight`` (how they were made before), are
measured in alternating blocks on one driver (``render_together_over_apart``,
``render_own_buffer_over_scene_buffer``). This machine's speed moves by up to 3x within minutes,
so these ratios are taken between measurements made side by side; ``render_over_lockstep`` alone
divides the runs' own numbers, seconds apart.
"""

from __future__ import annotations

import time

from lerobot_ff.benchmarks.report import machine_info, write_report

ACTION_FPS = 30.0
CAMERA_SIZES = {"cam": (640, 480), "cam320": (320, 240)}  # px, width x height
TARGETS = {"realtime_factor_nocam_min": 10.0, "driver_realtime_factor_cpu_min": 10.0}
DRIVER_SPEED_M_S = 0.05  # the driver-alone baseline's TCP speed


def make_devices(camera_size: tuple[int, int] | None, seed: int):
    from lerobot_ff.robots.ur_ff import UrFf, UrFfConfig
    from lerobot_ff.teleoperators.ff_scripted import FfScripted, FfScriptedConfig

    sim_cameras = {"front": camera_size, "wrist": camera_size} if camera_size else {}
    robot = UrFf(
        UrFfConfig(
            backend="mujoco",
            reference_mode="finite_difference",
            action_fps=ACTION_FPS,
            stiffness_translation=500.0,
            mass_translation=5.0,
            sim_cameras=sim_cameras,
            sim_seed=seed,
            id="bench",
        )
    )
    teleop = FfScripted(FfScriptedConfig(rate_hz=ACTION_FPS, id="bench"))
    teleop.connect()
    robot.connect()
    return robot, teleop


def operate(robot, teleop, actions: int) -> tuple[int, float, float]:
    """``actions`` frames of the task: observe (renders the cameras, if any), act, and reset the
    scene after each success. Returns (successes, wall s, CPU s of all threads spent observing)."""
    driver = robot.driver
    successes = 0
    observe_s = observe_cpu_s = 0.0
    for _ in range(actions):
        before, before_cpu = time.perf_counter(), time.process_time()
        robot.get_observation()
        observe_s += time.perf_counter() - before
        observe_cpu_s += time.process_time() - before_cpu
        robot.send_action(teleop.get_action())
        if driver.task_state()["success"]:
            successes += 1
            driver.reset_scene(None)
            robot.loop.reset()
    return successes, observe_s, observe_cpu_s


def run_task(sim_seconds: float, camera_size: tuple[int, int] | None, seed: int = 0) -> dict:
    """Operate the task for ``sim_seconds`` of simulated time; wall and CPU time of the whole loop."""
    cameras = camera_size is not None
    robot, teleop = make_devices(camera_size, seed)
    driver = robot.driver
    actions = round(sim_seconds * ACTION_FPS)
    try:
        start_sim, start_wall, start_cpu = driver.now(), time.perf_counter(), time.process_time()
        successes, render_s, render_cpu_s = operate(robot, teleop, actions)
        wall, cpu = time.perf_counter() - start_wall, time.process_time() - start_cpu
        simulated = driver.now() - start_sim
    finally:
        robot.disconnect()
        teleop.disconnect()
    frames = actions * (2 if cameras else 0)
    return {
        "cameras": ["front", "wrist"] if cameras else [],
        "camera_size": list(camera_size) if cameras else None,
        "sim_s": simulated,
        "wall_s": wall,
        "cpu_s": cpu,
        "realtime_factor": simulated / wall,
        "realtime_factor_cpu": simulated / cpu,
        "control_periods": round(simulated / driver.period_s),
        "wall_us_per_control_period": wall / (simulated / driver.period_s) * 1e6,
        "frames": frames,
        "observation_ms_per_frame": render_s / frames * 1e3 if frames else None,
        "observation_cpu_ms_per_frame": render_cpu_s / frames * 1e3 if frames else None,  # all threads
        "trials_succeeded": successes,
    }


def drive(driver, periods: int, twist) -> None:
    """Step ``driver`` alone for ``periods`` control periods as the control loop calls it: read the
    state and command ``twist`` (6,) [m/s; rad/s] by speedL each period (None: at rest, nothing
    read or commanded)."""
    for _ in range(periods):
        period_start = driver.init_period()
        if twist is not None:
            driver.read_state()
            driver.command_twist(twist, 1.0, driver.period_s)
        driver.wait_period(period_start)


def along_x(speed_m_s: float):
    """The twist (6,) [m/s; rad/s] of a TCP moving at ``speed_m_s`` along the base's x axis."""
    import numpy as np

    return np.array([speed_m_s, 0.0, 0.0, 0.0, 0.0, 0.0])


def back_and_forth(block: int):
    """The driver-alone baseline's twist in the ``block``-th of alternating blocks: along +x, then
    -x, so that the TCP stays in reach however many blocks run."""
    return along_x(DRIVER_SPEED_M_S if block % 2 == 0 else -DRIVER_SPEED_M_S)


def physics_only(periods: int, speed_m_s: float = DRIVER_SPEED_M_S) -> dict:
    """us per control period of the driver alone (state read, speedL by IK servo, physics, task
    monitor) moving at ``speed_m_s`` (0: at rest, no command); wall-clock and this thread's CPU time."""
    from lerobot_ff.sim.driver import MujocoDriver

    driver = MujocoDriver(camera_size=None)
    driver.connect()
    start, start_cpu = time.perf_counter(), time.thread_time()
    drive(driver, periods, along_x(speed_m_s) if speed_m_s else None)
    wall, cpu = time.perf_counter() - start, time.thread_time() - start_cpu
    driver.disconnect()
    return {
        "periods": periods,
        "speed_m_s": speed_m_s,
        "us_per_period": wall / periods * 1e6,
        "cpu_us_per_period": cpu / periods * 1e6,
        "realtime_factor_cpu": periods * driver.period_s / cpu,
        "substeps": driver.substeps,
    }


def stack_vs_driver(blocks: int, actions_per_block: int, seed: int = 0) -> dict:
    """us per control period of the lock-step stack without cameras (``ur_ff`` + ``ff_scripted``, as
    :func:`run_task` runs them) and of the driver alone, moving at 5 cm/s (the direction reversed
    every block, so it stays in reach) and at rest, in alternating blocks of the same simulated
    time: this machine's speed swings by more than the ratio's changes within a minute, so each
    ratio is taken between neighbouring blocks (medians over the blocks)."""
    import numpy as np

    from lerobot_ff.sim.driver import MujocoDriver

    robot, teleop = make_devices(None, seed)
    driver = MujocoDriver(camera_size=None)
    driver.connect()
    periods = round(actions_per_block / (ACTION_FPS * driver.period_s))
    per_period: dict[str, list[float]] = {"stack": [], "driver": [], "driver_at_rest": []}

    try:
        for block in range(blocks):
            simulated = robot.driver.now()
            began = time.perf_counter()
            operate(robot, teleop, actions_per_block)
            stack_periods = (robot.driver.now() - simulated) / robot.driver.period_s
            per_period["stack"].append((time.perf_counter() - began) / stack_periods * 1e6)
            for way, twist in (("driver", back_and_forth(block)), ("driver_at_rest", None)):
                began = time.perf_counter()
                drive(driver, periods, twist)
                per_period[way].append((time.perf_counter() - began) / periods * 1e6)
    finally:
        robot.disconnect()
        teleop.disconnect()
        driver.disconnect()
    stack_us = np.array(per_period["stack"])
    result = {f"{way}_us_per_control_period": float(np.median(t)) for way, t in per_period.items()}
    result["stack_over_driver"] = float(np.median(stack_us / np.array(per_period["driver"])))
    result["stack_over_driver_at_rest"] = float(np.median(stack_us / np.array(per_period["driver_at_rest"])))
    result["blocks"], result["periods_per_block"] = blocks, periods
    return result


def render_together_vs_apart(size: tuple[int, int], observations: int, blocks: int = 10) -> dict:
    """ms per observation of the front and wrist cameras rendered together (``render_all``, in
    parallel) and one after the other (``render`` each: the baseline), and, where the scene's
    ``offwidth`` x ``offheight`` is larger than ``size``, together into buffers of that size instead
    of their images' (the other baseline: how the renderers were made before), in alternating
    blocks of ``observations`` on one driver. Before each observation the driver moves one frame
    period at 5 cm/s (the direction reversed every block), timed: the physics of a frame, measured
    beside the renders it is compared with (``together_over_physics``)."""
    import numpy as np

    from lerobot_ff.sim.cameras import CameraRenderer
    from lerobot_ff.sim.driver import MujocoDriver

    driver = MujocoDriver(camera_size=size)
    driver.connect()
    cameras = {"front": None, "wrist": None}
    frame_periods = round(1.0 / (ACTION_FPS * driver.period_s))
    driver.render_all(cameras)  # sets the scene's render quality before the renderers below are made
    scene_buffer = (driver.model.vis.global_.offwidth, driver.model.vis.global_.offheight)
    in_scene_buffers = []
    if scene_buffer != size:
        in_scene_buffers = [
            CameraRenderer(driver.model, camera, size, buffer_size=scene_buffer) for camera in cameras
        ]

    def together_in_scene_buffers() -> list:
        with driver.lock:
            for renderer in in_scene_buffers:
                renderer.update_scene(driver.data)
        return [image.result() for image in [renderer.start_render() for renderer in in_scene_buffers]]

    ways = {
        "together": lambda: driver.render_all(cameras),
        "apart": lambda: [driver.render(camera) for camera in cameras],
    }
    if in_scene_buffers:
        ways["together_scene_buffer"] = together_in_scene_buffers
    times: dict[str, list[float]] = {way: [] for way in ways}
    physics: list[float] = []
    try:
        for render in ways.values():
            render()  # the renderers' GL contexts are made on the first render
        for block in range(blocks):
            twist = back_and_forth(block)
            for way, render in ways.items():
                for _ in range(observations):
                    began = time.perf_counter()
                    drive(driver, frame_periods, twist)
                    physics.append(time.perf_counter() - began)
                    began = time.perf_counter()
                    render()
                    times[way].append(time.perf_counter() - began)
    finally:
        for renderer in in_scene_buffers:
            renderer.close()
        driver.disconnect()
    result = {f"{way}_ms_per_observation": float(np.median(t)) * 1e3 for way, t in times.items()}
    result["physics_ms_per_frame"] = float(np.median(physics)) * 1e3
    result["together_over_physics"] = result["together_ms_per_observation"] / result["physics_ms_per_frame"]
    result["together_over_apart"] = result["together_ms_per_observation"] / result["apart_ms_per_observation"]
    result["scene_buffer_px"] = list(scene_buffer)
    if in_scene_buffers:
        result["own_buffer_over_scene_buffer"] = (
            result["together_ms_per_observation"] / result["together_scene_buffer_ms_per_observation"]
        )
    result["observations"] = observations * blocks
    return result


def print_table(runs: dict[str, dict], physics: dict, passed: dict) -> None:
    print(
        f"{'run':>8} {'sim s':>7} {'wall s':>7} {'RTF':>6} {'RTF cpu':>8} {'us/period':>10} {'ms/frame':>9} {'trials':>7}"
    )
    for name, run in runs.items():
        per_frame = run["observation_ms_per_frame"]
        print(
            f"{name:>8} {run['sim_s']:>7.1f} {run['wall_s']:>7.2f} {run['realtime_factor']:>6.1f} "
            f"{run['realtime_factor_cpu']:>8.1f} {run['wall_us_per_control_period']:>10.1f} "
            f"{'-' if per_frame is None else f'{per_frame:.1f}':>9} {run['trials_succeeded']:>7}"
        )
    print(
        f"driver alone (state + servo + physics + monitor): {physics['us_per_period']:.1f} us per 2 ms period "
        f"(real-time factor per CPU second {physics['realtime_factor_cpu']:.1f})"
    )
    for target, ok in passed.items():
        print(f"target {target}: {'pass' if ok else 'FAIL'}")


def main(output: str, quick: bool = False) -> int:
    """Run the benchmark, print its table and write the JSON report to ``output``."""
    nocam_s, cam_s, physics_periods = (2.0, 1.0, 1000) if quick else (60.0, 20.0, 20000)
    physics = physics_only(physics_periods)
    interleaved = stack_vs_driver(blocks=2 if quick else 20, actions_per_block=15 if quick else 90)
    render_ab = {
        name: render_together_vs_apart(size, 5 if quick else 30) for name, size in CAMERA_SIZES.items()
    }
    runs = {"nocam": run_task(nocam_s, camera_size=None)}
    for name, size in CAMERA_SIZES.items():
        runs[name] = run_task(cam_s, camera_size=size)
    periods_per_frame = 1.0 / (ACTION_FPS * 0.002)
    metrics = {
        "realtime_factor_nocam": runs["nocam"]["realtime_factor"],
        "realtime_factor_nocam_cpu": runs["nocam"]["realtime_factor_cpu"],
        "wall_us_per_control_period_nocam": runs["nocam"]["wall_us_per_control_period"],
        "driver_us_per_control_period": physics["us_per_period"],
        "driver_realtime_factor_cpu": physics["realtime_factor_cpu"],
        # the stack over the driver from alternating blocks (stack_vs_driver), not from the runs above:
        # this machine's speed moves between them by more than the ratio does
        "stack_us_per_control_period_interleaved": interleaved["stack_us_per_control_period"],
        "driver_us_per_control_period_interleaved": interleaved["driver_us_per_control_period"],
        "driver_at_rest_us_per_control_period_interleaved": interleaved[
            "driver_at_rest_us_per_control_period"
        ],
        "lockstep_over_driver": interleaved["stack_over_driver"],
        "lockstep_over_driver_at_rest": interleaved["stack_over_driver_at_rest"],
        "trials_succeeded_nocam": runs["nocam"]["trials_succeeded"],
    }
    for name in CAMERA_SIZES:
        per_frame_ms = runs[name]["observation_ms_per_frame"]
        metrics[f"realtime_factor_{name}"] = runs[name]["realtime_factor"]
        metrics[f"realtime_factor_{name}_cpu"] = runs[name]["realtime_factor_cpu"]
        metrics[f"observation_ms_per_frame_{name}"] = per_frame_ms
        # two cameras' renders per frame against the driver's physics of that frame, timed beside them
        metrics[f"render_over_physics_{name}"] = render_ab[name]["together_over_physics"]
        # ... and against the whole lock-step simulation of a frame without cameras (robot, operator, driver)
        metrics[f"render_over_lockstep_{name}"] = (
            2 * per_frame_ms * 1e3 / (runs["nocam"]["wall_us_per_control_period"] * periods_per_frame)
        )
        metrics[f"render_together_over_apart_{name}"] = render_ab[name]["together_over_apart"]
    metrics["render_own_buffer_over_scene_buffer_cam320"] = render_ab["cam320"][
        "own_buffer_over_scene_buffer"
    ]
    passed = {
        "realtime_factor_nocam_min": metrics["realtime_factor_nocam"] >= TARGETS["realtime_factor_nocam_min"],
        "driver_realtime_factor_cpu_min": metrics["driver_realtime_factor_cpu"]
        >= TARGETS["driver_realtime_factor_cpu_min"],
    }
    report = {
        "benchmark": "sim",
        "quick": quick,
        "settings": {
            "control_period_s": 0.002,
            "action_fps": ACTION_FPS,
            "camera_fps": ACTION_FPS,
            "camera_sizes": {name: list(size) for name, size in CAMERA_SIZES.items()},
            "reference_mode": "finite_difference",
            "operator": "ff_scripted at 30 Hz",
            "stiffness_translation_n_per_m": 500.0,
            "driver_speed_m_s": DRIVER_SPEED_M_S,
            "render": "MuJoCo offscreen (MUJOCO_GL=egl), shadows and reflections off, buffers of the image size",
        },
        "note": "shared machine: other processes compete for the CPUs, so the wall-clock factors are pessimistic",
        "machine": machine_info(),
        "runs": runs,
        "driver_alone": physics,
        "stack_vs_driver": interleaved,
        "render_together_vs_apart": render_ab,
        "metrics": metrics,
        "targets": TARGETS,
        "passed": passed,
    }
    print_table(runs, physics, passed)
    print(
        f"lock-step stack over the driver alone (alternating blocks): {metrics['lockstep_over_driver']:.2f}x "
        f"per control period ({interleaved['stack_us_per_control_period']:.1f} vs "
        f"{interleaved['driver_us_per_control_period']:.1f} us; over the driver at rest "
        f"{metrics['lockstep_over_driver_at_rest']:.2f}x)"
    )
    for name, ab in render_ab.items():
        in_scene_buffers = (
            f", {ab['together_scene_buffer_ms_per_observation']:.2f} ms together in "
            f"{ab['scene_buffer_px'][0]}x{ab['scene_buffer_px'][1]} buffers "
            f"(own buffers {ab['own_buffer_over_scene_buffer']:.2f}x)"
            if "own_buffer_over_scene_buffer" in ab
            else ""
        )
        print(
            f"{name}: two cameras per observation {ab['together_ms_per_observation']:.2f} ms rendered together, "
            f"{ab['apart_ms_per_observation']:.2f} ms one after the other ({ab['together_over_apart']:.2f}x)"
            f"{in_scene_buffers}; the physics of a frame {ab['physics_ms_per_frame']:.2f} ms: renders over "
            f"physics {ab['together_over_physics']:.2f}x, over the lock-step frame "
            f"{metrics[f'render_over_lockstep_{name}']:.2f}x (medians of {ab['observations']} each)"
        )
    write_report(report, output)
    return 0
