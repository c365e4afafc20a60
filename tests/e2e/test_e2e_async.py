"""LeRobot's async inference drives ``ur_ff``: the stock ``policy_server`` (a process of its own on
127.0.0.1, no lerobot_ff loaded there) serves a tiny ACT (tests/helpers/tiny_act.py: trained a few steps on the session's recording) to the stock
``RobotClient`` in this process (tests/helpers/async_inference.py), the robot on MuJoCo in real time,
in position, finite-difference and spline mode; a server that disappears mid-run and chunks the
robot must not execute stop the robot with the cause named; the stock ``robot_client`` command that
gives up on its server leaves the robot disconnected and exits with status 0; ``bench
async-seams-grpc``'s measurement of the reference jumps at chunk changes, in a quick form.

One server and its checkpoints are shared by the module; a second server is the one that disappears.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from lerobot_ff.async_inference.hook import STOP_CAUSE
from lerobot_ff.contracts import POSE_KEYS
from lerobot_ff.robots.ur_ff import UrFfConfig
from lerobot_ff.robots.ur_ff.async_settings import RECOMMENDED_AGGREGATE
from tests.helpers.async_inference import ClientRun, LocalPolicyServer, free_port, robot_client_module
from tests.helpers.tiny_act import CHUNK, home_pose, make_tiny_act_checkpoint, train_tiny_act

pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parents[2]
FPS = 15  # Hz: the client's actions and the robot's action_fps
CAMERAS = {"front": (64, 48)}  # px
RUN_S = 3.0  # s of real-time simulation a client runs
WATCHDOG_HZ = UrFfConfig().watchdog_min_frequency_hz  # the controller's bound on a silent loop


@pytest.fixture(scope="module")
def workdir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("async")


@pytest.fixture(scope="module")
def checkpoints(workdir, sim_dataset) -> dict[str, Path]:
    """``ur_ff``: the tiny ACT trained 5 steps on the session's recording (64 x 48 front camera,
    15 fps); the others built broken on purpose: actions for a 6-D robot, non-finite actions."""
    center = home_pose()
    return {
        "ur_ff": train_tiny_act(sim_dataset.root, sim_dataset.repo_id, workdir / "ur_ff", steps=5),
        "six_dimensional": make_tiny_act_checkpoint(workdir / "six", CAMERAS, center, action_dim=6),
        "non_finite": make_tiny_act_checkpoint(workdir / "nan", CAMERAS, np.full(6, np.nan)),
    }


@pytest.fixture(scope="module")
def servers(workdir):
    """Two stock servers, started together: ``shared`` for the module, ``doomed`` killed by a test."""
    started = {name: LocalPolicyServer(workdir, FPS) for name in ("shared", "doomed")}
    try:
        with ThreadPoolExecutor(2) as pool:
            list(pool.map(LocalPolicyServer.wait_ready, started.values()))
        yield started
    finally:
        for server in started.values():
            server.kill()


@pytest.fixture(scope="module")
def client_module(workdir):
    return robot_client_module(workdir)


def client_config(server, checkpoint, mode, telemetry_dir, aggregate=None):
    from lerobot.async_inference.configs import RobotClientConfig

    robot = UrFfConfig(
        backend="mujoco",
        sim_realtime=True,
        sim_seed=0,
        reference_mode=mode,
        action_fps=FPS,
        sim_cameras=CAMERAS,
        telemetry_dir=str(telemetry_dir),
    )
    return RobotClientConfig(
        policy_type="act",
        pretrained_name_or_path=str(checkpoint),
        robot=robot,
        actions_per_chunk=CHUNK,
        server_address=server.address,
        fps=FPS,
        aggregate_fn_name=aggregate or RECOMMENDED_AGGREGATE[mode],
    )


def run_log(folder: Path) -> dict[str, np.ndarray]:
    (path,) = folder.glob("run_*.npz")
    with np.load(path) as log:
        return {key: log[key] for key in log.files}


def inferences(server: LocalPolicyServer) -> list[bool]:
    """Per inference the server logged so far: whether its observation was a must-go one."""
    lines = server.log.read_text().splitlines()
    return [line.endswith("(must_go: True)") for line in lines if "Running inference for observation" in line]


def pose(action: dict) -> np.ndarray:
    return np.array([action[key] for key in POSE_KEYS])


@pytest.mark.parametrize("mode", ["position", "finite_difference", "spline"])
def test_the_stock_client_and_server_drive_ur_ff(servers, checkpoints, client_module, tmp_path, mode):
    server = servers["shared"]
    inferred_before = len(inferences(server))
    run = ClientRun(client_module, client_config(server, checkpoints["ur_ff"], mode, tmp_path))
    assert run.started
    assert not run.run(RUN_S), getattr(run.client, STOP_CAUSE, None)  # ran until told to stop
    # The server inferred only must-go observations (the client's queue empty): ur_ff's state in m
    # and rad never moves by the norm 1 its similarity filter asks, so chunks do not overlap.
    must_go = inferences(server)[inferred_before:]
    assert len(must_go) >= 2 and all(must_go)
    assert not run.client.robot.is_connected
    assert len(run.actions) >= 2 * CHUNK  # several chunks executed
    executed = np.array([pose(action) for action in run.actions])
    assert np.isfinite(executed).all()
    assert np.ptp(executed[:, :3], axis=0).max() > 1e-4  # m: the chunks moved the target
    log = run_log(tmp_path)
    assert np.isfinite(log["x_d"]).all() and np.isfinite(log["command"]).all()
    # The robot stopped where the last action asked, within 0.1 mm. Its reference's last twist is
    # not asserted: disconnect() waits for the rest at most twice the rest time on the wall clock,
    # and at load average 12 a finite-difference run ended 24 um short of the target, another at
    # 13 mm/s a few ms before it.
    np.testing.assert_allclose(log["x_d"][-1, :3], executed[-1, :3], atol=1e-4)
    feedforward = np.abs(log["xd_d"][:, :3]).max()  # m/s
    assert feedforward == 0.0 if mode == "position" else feedforward > 1e-4


def test_the_real_transport_measures_smaller_seam_jumps_in_spline_mode(
    servers, checkpoints, client_module, tmp_path
):
    """``bench async-seams-grpc`` in a quick form: the stock client behind the shared server in both
    modes and the same tiny ACT through lerobot-rollout's sync engine, measured from the telemetry."""
    from lerobot_ff.benchmarks.async_grpc import client_run, rollout_run

    model = checkpoints["ur_ff"]
    runs = {
        mode: client_run(
            servers["shared"].address,
            model,
            mode,
            RECOMMENDED_AGGREGATE[mode],
            RUN_S,
            tmp_path,
            client_module,
        )
        for mode in ("finite_difference", "spline")
    }
    runs["sync"] = rollout_run(model, "finite_difference", RUN_S, tmp_path)
    for name, run in runs.items():
        assert run["chunks"] >= 2 and run["seams"] >= 1, (name, run["chunks"], run["seams"])
        assert run["actions"] >= 2 * CHUNK, (name, run["actions"])
        assert len(run["velocity_jumps_inside"]) > 0 and np.isfinite(run["velocity_jumps_seam"]).all()
    fd, spline = runs["finite_difference"], runs["spline"]
    # Control points blend into a C2 curve; poses step the finite difference's velocity feedforward.
    assert spline["velocity_jumps_seam"].max() < 0.5 * fd["velocity_jumps_seam"].max()
    assert fd["acceleration_jumps_seam"].max() == 0.0 < spline["acceleration_jumps_seam"].max()


def test_a_server_that_disappears_stops_the_robot_with_its_cause(
    servers, checkpoints, client_module, tmp_path
):
    server = servers["doomed"]
    run = ClientRun(client_module, client_config(server, checkpoints["ur_ff"], "finite_difference", tmp_path))
    times: list[float] = []
    send = run.client.robot.send_action
    run.client.robot.send_action = lambda action: (times.append(time.monotonic()), send(action))[1]
    assert run.started
    deadline = time.monotonic() + 60.0
    while len(times) < CHUNK and time.monotonic() < deadline:
        run.client.shutdown_event.wait(0.05)  # the client executes its first chunk
    assert len(times) >= CHUNK
    server.kill()
    killed = time.monotonic()
    assert run.run(30.0), "the client kept running without its server"
    cause = getattr(run.client, STOP_CAUSE)
    assert server.address in cause and "UNAVAILABLE" in cause
    assert not run.client.robot.is_connected
    # The client notices within the watchdog's bound; its control loop, which sends one action per
    # period, may already be inside the period that sends the next one (0.112 s measured once).
    last_action_after_s = max(times) - killed
    assert last_action_after_s < 1.0 / WATCHDOG_HZ + 1.0 / FPS, (
        f"an action {last_action_after_s:.3f} s after the server died"
    )
    log = run_log(tmp_path)
    assert np.abs(log["xd_d"][-1]).max() < 1e-9  # at rest at its last target


@pytest.mark.parametrize(
    ("checkpoint", "cause"),
    [("six_dimensional", "shape (6,), the robot takes (7,)"), ("non_finite", "not finite")],
)
def test_a_chunk_the_robot_must_not_execute_is_refused(
    servers, checkpoints, client_module, tmp_path, checkpoint, cause
):
    config = client_config(servers["shared"], checkpoints[checkpoint], "finite_difference", tmp_path)
    run = ClientRun(client_module, config)
    assert run.started
    assert run.run(60.0), "the client executed the chunk"
    assert cause in getattr(run.client, STOP_CAUSE)
    assert run.actions == []  # nothing of it reached the robot
    log = run_log(tmp_path)
    assert np.isfinite(log["x_d"]).all()
    assert np.ptp(log["x_d"][:, :3], axis=0).max() < 1e-9  # the reference never left the start pose


def test_the_robot_client_command_that_gives_up_disconnects_and_exits_cleanly(checkpoints, workdir, tmp_path):
    """The stock command against a port nothing listens on: 'Failed to connect to policy server', and
    it returns without disconnecting; lerobot_ff's exit hook disconnects the robot (its run saved)."""
    env = {**os.environ, "PYTHONPATH": str(REPO), "MUJOCO_GL": "egl", "HF_HUB_OFFLINE": "1"}
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "lerobot.async_inference.robot_client",
            "--robot.type=ur_ff",
            "--robot.backend=mujoco",
            "--robot.sim_realtime=true",
            f"--robot.action_fps={FPS}",
            "--robot.sim_cameras={front: [64, 48]}",
            f"--robot.telemetry_dir={tmp_path}",
            f"--server_address=127.0.0.1:{free_port()}",
            "--policy_type=act",
            f"--pretrained_name_or_path={checkpoints['ur_ff']}",
            f"--actions_per_chunk={CHUNK}",
            f"--fps={FPS}",
            f"--aggregate_fn_name={RECOMMENDED_AGGREGATE['finite_difference']}",
        ],
        cwd=workdir,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stdout[-3000:]  # not -11 (SIGSEGV)
    assert "Failed to connect to policy server" in proc.stdout
    assert "ending without disconnect(): disconnecting it now" in proc.stdout
    assert len(run_log(tmp_path)["t"]) > 0
