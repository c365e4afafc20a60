"""The policy study (the lerobot_ff.experiments.policy_study package): its statistics, metrics, caching,
training command and report on synthetic records, the probe preset's settings, and (slow) the
quick preset end to end and the probe's rollouts on its checkpoints."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from lerobot_ff.experiments.policy_study.app import register_configs, run_study
from lerobot_ff.experiments.policy_study.config import ROWS, PolicyStudyConfig, cached, mark_done, stage_key
from lerobot_ff.experiments.policy_study.rollout import velocity_jumps
from lerobot_ff.experiments.policy_study.table import PAPER_TABLE_II, summarise_study, table_ii
from lerobot_ff.experiments.policy_study.training import train_command
from lerobot_ff.experiments.results import results_document, write_results
from lerobot_ff.sim.placement import CAUSES
from tests.helpers.study import study_records

REPO = Path(__file__).resolve().parents[2]


TIMES = {
    "position": [7.0, 7.5, 8.0, 7.2, 7.8, None],
    "finite_difference": [6.0, 6.2, 6.1, 5.9, 6.3, 6.0],
    "ablation": [9.5, 10.2, 9.9, 10.5, None, None],
}


def test_the_ablation_is_tested_for_an_increase_and_the_others_for_a_decrease():
    by_row = {s["controller"]: s for s in summarise_study(study_records(TIMES))}
    assert list(by_row) == ["position", "finite_difference", "ablation"]  # the ablation after the controllers
    fd, ablation = by_row["finite_difference"], by_row["ablation"]
    assert (
        fd["welch_alternative"] == "less"
        and fd["welch_t_vs_baseline"] < 0
        and fd["welch_p_vs_baseline"] < 0.01
    )
    assert ablation["welch_alternative"] == "greater"
    assert ablation["welch_t_vs_baseline"] > 0 and ablation["welch_p_vs_baseline"] < 0.01
    assert by_row["position"]["successes"] == 5 and by_row["position"]["success_rate"] == pytest.approx(5 / 6)
    assert by_row["position"]["completion_var_s2"] == pytest.approx(np.var([7.0, 7.5, 8.0, 7.2, 7.8], ddof=1))
    assert fd["seam_jump_mean_mps"] == pytest.approx(0.05)


def test_table_ii_puts_the_papers_numbers_beside_ours_with_the_direction_of_each_test():
    table = table_ii(summarise_study(study_records(TIMES)))
    rows = {line.split("|")[1].strip(): line for line in table.splitlines() if line.startswith("| ")}
    assert "yes (increase)" in rows["ablation: FF-trained, position-only rollout"]
    assert "yes (decrease)" in rows["finite-difference velocity FF"]
    assert "10.01, 6.10, 49, 7.47, < 0.001" in rows["ablation: FF-trained, position-only rollout"]
    assert f"{PAPER_TABLE_II['position'][0]:.2f}" in rows["position only (baseline)"]
    assert "83% (5/6)" in rows["position only (baseline)"]


def test_velocity_jumps_separate_chunk_seams_from_the_other_frames():
    rate_hz, period, frames = 10.0, 5, 20
    t = np.arange(0, frames / rate_hz, 0.002)
    velocity = np.zeros((len(t), 6))
    for k in range(frames):  # a velocity step of 0.01 m/s at every frame, of 0.1 m/s at every seam
        step = 0.1 if k and k % period == 0 else 0.01
        velocity[t >= k / rate_hz - 1e-9, 0] += step
    seams, interior = velocity_jumps({"t": t, "xd_d": velocity}, frames, rate_hz, period)
    assert seams == pytest.approx(0.1) and interior == pytest.approx(0.01)


def test_stages_are_cached_by_their_settings(tmp_path):
    config = PolicyStudyConfig()
    settings = config.train_settings("spline")
    assert not cached(tmp_path, settings)
    mark_done(tmp_path, settings)
    assert cached(tmp_path, settings)
    other = PolicyStudyConfig(steps=config.steps + 1).train_settings("spline")
    assert not cached(tmp_path, other) and stage_key(other) != stage_key(settings)
    # what the demonstrations do not depend on leaves their key alone
    assert PolicyStudyConfig(steps=1, trials=3).demo_settings() == config.demo_settings()


def test_training_is_stock_lerobot_train_with_the_configs_policy_overrides(tmp_path):
    config = PolicyStudyConfig(
        policy_type="diffusion", policy={"n_action_steps": 8, "use_amp": False}, steps=7
    )
    command = train_command(config, "position", tmp_path / "data", tmp_path / "run")
    assert command[1:3] == ["-m", "lerobot_ff.training"]  # lerobot-train, its frames from memory
    stock = train_command(
        replace(config, train_reader="stock"), "position", tmp_path / "data", tmp_path / "run"
    )
    assert stock[1:3] == ["-m", "lerobot.scripts.lerobot_train"]
    assert stock[3:] == command[3:]  # the same arguments
    assert replace(config, train_reader="stock").train_settings("position") == config.train_settings(
        "position"
    )
    with pytest.raises(ValueError, match="train_reader"):
        PolicyStudyConfig(train_reader="fast")
    for arg in (
        "--policy.type=diffusion",
        "--policy.n_action_steps=8",
        "--policy.use_amp=false",
        "--steps=7",
    ):
        assert arg in command


def test_train_options_reach_lerobot_train_flattened_and_key_the_checkpoint(tmp_path):
    schedule = {"type": "cosine_decay_with_warmup", "peak_lr": 3e-4, "decay_lr": 3e-6}
    config = PolicyStudyConfig(train={"use_policy_training_preset": False, "scheduler": schedule})
    command = train_command(config, "position", tmp_path / "data", tmp_path / "run")
    for arg in (
        "--use_policy_training_preset=false",
        "--scheduler.type=cosine_decay_with_warmup",
        "--scheduler.peak_lr=0.0003",
    ):
        assert arg in command
    assert stage_key(config.train_settings("position")) != stage_key(
        PolicyStudyConfig().train_settings("position")
    )
    assert "train" not in PolicyStudyConfig().train_settings("position")  # earlier checkpoints keep their key
    with pytest.raises(ValueError, match="train must not set"):
        PolicyStudyConfig(train={"steps": 5})


def test_a_mapping_policy_option_reaches_lerobot_train_whole(tmp_path):
    """ACT normalises no ENV feature unless its normalization_mapping says so: a dict-valued
    option must reach draccus as one value, not as dotted keys it refuses."""
    import draccus
    from lerobot.configs.types import NormalizationMode
    from lerobot.policies.act.configuration_act import ACTConfig

    mapping = {"VISUAL": "MEAN_STD", "STATE": "MEAN_STD", "ENV": "MEAN_STD", "ACTION": "MEAN_STD"}
    config = PolicyStudyConfig(policy_type="act", policy={"normalization_mapping": mapping})
    command = train_command(config, "position", tmp_path / "data", tmp_path / "run")
    policy_args = [arg.replace("--policy.", "--", 1) for arg in command if arg.startswith("--policy.")]
    policy_args = [arg for arg in policy_args if not arg.startswith(("--type=", "--device="))]
    parsed = draccus.parse(ACTConfig, args=policy_args)
    assert parsed.normalization_mapping["ENV"] is NormalizationMode.MEAN_STD
    assert not any(arg.startswith("--policy.normalization_mapping.") for arg in command)


def test_operator_options_reach_the_screening_and_the_recordings_and_key_the_datasets(tmp_path):
    """``operator`` (other FfScriptedConfig fields: a searching, less precise operator) goes into
    every recorded demonstration's teleoperator and the screening's episodes, and into the
    datasets' cache key only when set (earlier recordings keep theirs)."""
    from lerobot_ff.experiments.episode import EpisodeConfig, make_devices
    from lerobot_ff.experiments.policy_demos import Demonstration, demonstration_config

    options = {"perception_error_m": 0.0015, "search_step_m": 0.002}
    config = PolicyStudyConfig(operator=options)
    assert config.demo_settings()["operator"] == options
    assert "operator" not in PolicyStudyConfig().demo_settings()
    assert stage_key(config.demo_settings()) != stage_key(PolicyStudyConfig().demo_settings())
    recording = demonstration_config(
        tmp_path / "d", "local/d", "position", Demonstration(seed=3, duration_s=2.0), 15.0, 500.0, 5.0,
        False, config.operator,
    )  # fmt: skip
    assert (recording.teleop.search_step_m, recording.teleop.perception_error_m) == (0.002, 0.0015)
    assert recording.teleop.seed == 3  # the study's own fields stay the study's
    robot, teleop = make_devices(EpisodeConfig(seed=3, operator=options))
    try:
        robot.send_action(teleop.get_action())  # the operator of the trial now exists
        assert teleop.operator.skill.search_step_m == 0.002
        assert teleop.operator.skill.perception_error_m == 0.0015
    finally:
        robot.disconnect()
        teleop.disconnect()
    with pytest.raises(ValueError, match="operator must not set"):
        PolicyStudyConfig(operator={"seed": 1})
    with pytest.raises(ValueError, match="search_step_m"):
        PolicyStudyConfig(operator={"search_step_m": -0.001})


def test_dart_demonstrations_record_the_operators_action_and_execute_the_offset(tmp_path):
    """With ``dart_noise_m`` the study's recording hands record() the executed-action processor:
    LeRobot 0.6.1's record_loop stores teleop_action_processor's action and sends
    robot_action_processor's (pinned here). The dataset then holds the operator's own actions and
    the perturbed states, frame for frame those of a lock-step trial in which the robot executed
    the offsets (tests/helpers/operator_trials.py), not those of the trial without them."""
    import inspect

    import lerobot.scripts.lerobot_record as lerobot_record
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from lerobot_ff.experiments.policy_demos import Demonstration, record_demonstrations
    from tests.helpers.operator_trials import dart_trial

    loop = inspect.getsource(lerobot_record).split("def record_loop(", 1)[1].split("\ndef ", 1)[0]
    assert "action_values = act_processed_teleop" in loop
    assert "robot_action_to_send = robot_action_processor((act_processed_teleop, obs))" in loop
    assert "_sent_action = robot.send_action(robot_action_to_send)" in loop
    assert "build_dataset_frame(dataset.features, action_values, prefix=ACTION)" in loop
    sigma, frames = 0.002, 100
    root = tmp_path / "dart"
    record_demonstrations(
        root, "local/dart", "finite_difference", [Demonstration(seed=0, duration_s=frames / 15)],
        15.0, 500.0, 5.0, tmp_path / "record.log", progress=False, operator={"dart_noise_m": sigma},
    )  # fmt: skip
    data = LeRobotDataset("local/dart", root=root).hf_dataset.with_format("numpy")
    actions, states = np.stack(data["action"]), np.stack(data["observation.state"])
    perturbed, plain = dart_trial(sigma, seed=0), dart_trial(0.0, seed=0)
    assert len(actions) == frames and len(perturbed["action"]) > frames
    np.testing.assert_array_equal(actions[:, :2], perturbed["action"][:frames].astype(np.float32))
    np.testing.assert_array_equal(states[:, :2], perturbed["tcp"][:frames].astype(np.float32))
    executed = perturbed["executed"][:frames] - perturbed["action"][:frames]
    assert np.abs(executed).max() > 0.5 * sigma  # the robot did execute offsets in this episode
    both = min(frames, len(plain["tcp"]))  # the plain trial succeeds sooner
    assert np.abs(states[:both, :2] - plain["tcp"][:both].astype(np.float32)).max() > 0.5 * sigma


def test_record_episodes_end_after_the_frames_asked_for():
    """frames_limit stands in for record()'s keyboard flags: its loop reads exit_early once before
    each frame and no other flag, record() reads stop_recording before and after each episode
    (pinned here: LeRobot 0.6.1's names); each episode reads False for the frames asked for, then
    True; the stock listener is back afterwards. The quick preset's and the demo's tests check it
    through record()."""
    import inspect
    import re

    import lerobot.scripts.lerobot_record as lerobot_record
    from lerobot.utils.keyboard_input import init_keyboard_listener

    from lerobot_ff.experiments.recording import FramesLimit, frames_limit

    assert not inspect.signature(lerobot_record.init_keyboard_listener).parameters
    source = inspect.getsource(lerobot_record)
    loop = source.split("def record_loop(", 1)[1].split("\ndef ", 1)[0]
    assert "    events: dict," in loop and 'if events["exit_early"]:' in loop  # record_loop is decorated
    assert set(re.findall(r'events\["(\w+)"\]', loop)) == {"exit_early"}
    record = source.split("\ndef record(", 1)[1].split("\ndef ", 1)[0]
    assert 'while recorded_episodes < cfg.dataset.num_episodes and not events["stop_recording"]:' in record
    assert 'if not events["stop_recording"] and (' in record  # after each episode
    events = FramesLimit(3)
    assert set(events) == {"exit_early", "rerecord_episode", "stop_recording"}
    for _ in range(2):  # two episodes as record() reads the flags
        assert events["stop_recording"] is False
        assert [events["exit_early"] for _ in range(5)] == [False, False, False, True, True]
        events["exit_early"] = False  # what record_loop does when it ends early
        assert events["stop_recording"] is False and events["rerecord_episode"] is False
    with frames_limit(2):
        listener, events = lerobot_record.init_keyboard_listener()
        assert listener is None and isinstance(events, FramesLimit) and events.frames_left == 2
    assert lerobot_record.init_keyboard_listener is init_keyboard_listener


def test_one_recording_config_for_the_demo_and_the_study(tmp_path):
    """Both record through experiments.recording.record_config: the cube-in-hole task, no reset time,
    nothing pushed; a rate that is no integer fps is refused."""
    from lerobot_ff.demo import QUICK, RATE_HZ, recording_config
    from lerobot_ff.experiments.policy_demos import Demonstration, demonstration_config
    from lerobot_ff.experiments.recording import episode_frames

    demo = recording_config(tmp_path / "demo", QUICK)
    study = demonstration_config(
        tmp_path / "study",
        "local/s",
        "position",
        Demonstration(seed=3, duration_s=2.0),
        15.0,
        500.0,
        5.0,
        False,
    )
    for config in (demo, study):
        assert config.dataset.reset_time_s == 0 and not config.dataset.push_to_hub
        assert config.dataset.single_task == demo.dataset.single_task
    assert episode_frames(demo) == round(QUICK.episode_time_s * RATE_HZ) and episode_frames(study) == 30
    assert (demo.dataset.num_episodes, demo.dataset.video, study.dataset.video) == (
        QUICK.episodes,
        True,
        False,
    )
    with pytest.raises(ValueError, match="fps is an integer"):
        demonstration_config(
            tmp_path / "x",
            "local/x",
            "position",
            Demonstration(seed=3, duration_s=2.0),
            15.5,
            500.0,
            5.0,
            False,
        )


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"rows": ["finite_difference"]}, "baseline"),
        ({"rows": ["nope", "position"]}, "rows"),
        ({"trials": 0}, "trials"),
        ({"first_seed": 1150, "trials": 100}, "held out"),  # rollouts on demonstration seeds
    ],
)
def test_config_refuses_bad_values(kwargs, match):
    with pytest.raises(ValueError, match=match):
        PolicyStudyConfig(**kwargs)


def test_lerobot_ff_report_redraws_a_studys_table_and_plots(tmp_path):
    from lerobot_ff.experiments.report import report

    records = study_records(TIMES)
    path = write_results(
        results_document("policy_study", {}, records, summarise_study(records)), tmp_path / "results.json"
    )
    document, files = report(path)
    assert {"table", "cumulative_success", "completion_times", "seam_jumps"} <= set(files)
    assert files["table"].read_text().startswith("| row | mean s |")
    assert {s["controller"] for s in document["summary"]} == set(TIMES)


def test_lerobot_ff_report_loads_the_studys_table_alone():
    """The report imports the study's table module, none of its stages (recording, training, rollout)."""
    code = (
        "import sys, lerobot_ff.experiments.report; "
        "print(sorted(m for m in sys.modules if m.startswith('lerobot_ff.experiments.policy_study')))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.split("\n")[-2] == str(
        [
            "lerobot_ff.experiments.policy_study",
            *(f"lerobot_ff.experiments.policy_study.{m}" for m in ("config", "table")),
        ]
    ), done.stdout


CONFIG_DIR = REPO / "configs" / "experiments"


def run_study_command(
    tmp_path: Path, out: str, *overrides: str, config_name: str = "policy_study_quick"
) -> dict:
    """The study's Hydra app in a subprocess, its run in ``tmp_path / out`` and its cache in
    ``tmp_path / "cache"``; the results document."""
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), env.get("PYTHONPATH", "")])
    command = [
        sys.executable, "-m", "lerobot_ff.experiments.policy_study",
        "--config-dir", str(CONFIG_DIR), "--config-name", config_name,
        f"hydra.run.dir={tmp_path / out}", f"cache_dir={tmp_path / 'cache'}", "progress=false", *overrides,
    ]  # fmt: skip
    done = subprocess.run(command, capture_output=True, text=True, env=env, timeout=600, cwd=tmp_path)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    return json.loads((tmp_path / out / "results.json").read_text())


@pytest.fixture(scope="module")
def quick_study(tmp_path_factory) -> tuple[Path, dict]:
    """The quick preset run once from an empty cache (its datasets and tiny checkpoints under
    ``<folder>/cache``, shared by the tests of this module): (folder, results document)."""
    folder = tmp_path_factory.mktemp("policy_study_quick")
    return folder, run_study_command(folder, "first")


@pytest.mark.slow
def test_the_quick_preset_runs_the_pipeline_end_to_end_and_caches_its_stages(quick_study):
    """Recording, conversion, three lerobot-train runs, rollouts of every row, the report; then a
    re-run that takes the datasets and checkpoints from the cache."""
    tmp_path, first = quick_study
    for summary in first["summary"]:  # one cause per trial (the tiny policies fail within 2 s)
        assert sum(summary["failures"]["causes"].values()) == summary["episodes"], summary
    assert [s["controller"] for s in first["summary"]] == list(ROWS)
    assert all(s["episodes"] == 2 for s in first["summary"])
    assert first["run"]["policies_trained"] == ["position", "finite_difference", "spline"]
    assert not first["run"]["datasets_from_cache"]
    for name in ("table_ii.md", "cumulative_success.png", "completion_times.png"):
        assert (tmp_path / "first" / name).stat().st_size > 0
    datasets = {name: Path(root) for name, root in first["run"]["datasets"].items()}
    info = json.loads((datasets["spline"] / "meta" / "info.json").read_text())
    assert info["features"]["observation.environment_state"]["names"][:3] == ["cube.x", "cube.y", "cube.z"]
    assert len(info["features"]["observation.state"]["names"]) == 7
    assert info["total_episodes"] == 2
    assert len(list((datasets["position"] / "meta" / "ff_telemetry").glob("episode_*.npz"))) == 2
    # every episode has exactly the frames asked for, whatever the wall clock did (frames_limit)
    recorded = json.loads((datasets["position"].parent / "demonstrations.json").read_text())
    for controller, report in recorded.items():
        assert all(demo["frames"] == demo["frames_wanted"] for demo in report), (controller, report)
        total = json.loads((datasets[controller] / "meta" / "info.json").read_text())["total_frames"]
        assert total == sum(demo["frames_wanted"] for demo in report), controller
    # the joined demonstrations keep how they were recorded (the policy guard and the checkpoints need it)
    for name, mode, action_space in (
        ("position", "position", "pose"),
        ("finite_difference", "finite_difference", "pose"),
        ("spline", "finite_difference", "bspline"),
    ):
        provenance = json.loads((datasets[name] / "meta" / "lerobot_ff.json").read_text())
        assert provenance["action_space"] == action_space, (name, provenance)
        assert provenance["recording"]["reference_mode"] == mode, (name, provenance)
        assert provenance["recording"]["episodes"] == [0, 1], (name, provenance)

    # the study's policies normalise the privileged state too (ACT's default would leave it in raw m, rad)
    preprocessor = json.loads(
        (Path(first["run"]["policies"]["position"]) / "policy_preprocessor.json").read_text()
    )
    norm_maps = [
        step["config"]["norm_map"] for step in preprocessor["steps"] if "norm_map" in step.get("config", {})
    ]
    assert norm_maps and all(norm_map.get("ENV") == "MEAN_STD" for norm_map in norm_maps), norm_maps

    # the re-run in this process (the Hydra app's start is checked above): the suite pays no second start
    config = compose_study(
        "policy_study_quick",
        f"cache_dir={tmp_path / 'cache'}",
        "progress=false",
        output_dir=str(tmp_path / "second"),
    )
    second, _ = run_study(config)
    assert second["run"]["datasets_from_cache"] and second["run"]["policies_trained"] == []
    assert [e["seed"] for e in second["episodes"]] == [e["seed"] for e in first["episodes"]]


PROBE_SUITE_TRIALS = 3  # per row: the suite checks the probe's pipeline, in about 30 s


@pytest.mark.slow
def test_the_probe_runs_on_the_quick_presets_cached_checkpoints_with_one_cause_per_trial(quick_study):
    """The probe's rollouts (``+probe=rollouts``: held-out seeds from 200, cached checkpoints only)
    on the quick preset's datasets and tiny checkpoints: nothing recorded or trained, and every
    row's causes add up to its trials."""
    tmp_path, _ = quick_study
    config = compose_study(
        "policy_study_quick",
        "+probe=rollouts",
        f"trials={PROBE_SUITE_TRIALS}",
        f"cache_dir={tmp_path / 'cache'}",
        "progress=false",
        output_dir=str(tmp_path / "probe"),
    )
    probe, _ = run_study(config)  # in this process: the suite pays no second start of LeRobot
    assert probe["run"]["datasets_from_cache"] and probe["run"]["policies_trained"] == []
    assert probe["experiment"] == "policy_study_probe"
    assert sorted({e["seed"] for e in probe["episodes"]}) == list(range(200, 200 + PROBE_SUITE_TRIALS))
    assert [s["controller"] for s in probe["summary"]] == list(ROWS)
    for summary in probe["summary"]:
        causes = summary["failures"]["causes"]
        assert list(causes) == list(CAUSES)
        assert sum(causes.values()) == summary["episodes"] == PROBE_SUITE_TRIALS, summary
        assert causes["success"] == summary["successes"]
    for episode in probe["episodes"]:
        attempted = episode["placement_offset_m"] is not None
        assert attempted == (episode["placement_time_s"] is not None)
        if episode["cause"] in ("placed_off_axis", "jammed"):
            assert attempted and episode["placement_within_capture"] == (episode["cause"] == "jammed")
        if episode["cause"] in ("never_grasped", "dropped_in_transfer", "timeout"):
            assert not attempted
        assert episode["cube_lifted"] or episode["cause"] in ("never_grasped", "force_stop")
    table = (tmp_path / "probe" / "table_ii.md").read_text()
    assert "| row | trials | success | force stop | never grasped |" in table


def compose_study(config_name: str, *overrides: str, output_dir: str = "unused") -> PolicyStudyConfig:
    """A preset of configs/experiments as the Hydra app builds it, ``output_dir`` instead of Hydra's."""
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    register_configs()
    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base=None):
        cfg = compose(config_name, overrides=[f"output_dir={output_dir}", *overrides])
    return PolicyStudyConfig(**OmegaConf.to_container(cfg, resolve=True))


def test_the_probe_preset_is_the_committed_study_on_20_held_out_seeds_per_row():
    probe, study = compose_study("policy_study_probe"), compose_study("policy_study")
    assert probe.demo_settings() == study.demo_settings()  # the study's cached datasets and checkpoints
    assert all(
        probe.train_settings(d) == study.train_settings(d)
        for d in ("position", "finite_difference", "spline")
    )
    assert (probe.trials, probe.rows, probe.timeout_s, probe.build_missing) == (20, study.rows, 20.0, False)
    seeds = set(range(probe.first_seed, probe.first_seed + probe.trials))
    assert not seeds & set(range(study.demo_first_seed, study.demo_first_seed + study.demo_candidates))
    assert not seeds & set(range(study.first_seed, study.first_seed + study.trials))  # not the study's trials
    quick = compose_study("policy_study_quick", "+probe=rollouts")  # what the suite runs
    assert (quick.steps, quick.first_seed, quick.build_missing) == (5, probe.first_seed, False)


def test_without_its_cache_the_probe_stops_before_recording_anything(tmp_path):
    config = PolicyStudyConfig(
        build_missing=False,
        cache_dir=str(tmp_path / "cache"),
        output_dir=str(tmp_path / "out"),
        progress=False,
    )
    with pytest.raises(FileNotFoundError, match="build_missing=false"):
        run_study(config)
    assert not (tmp_path / "cache").exists()
    assert "build_missing" not in config.settings()  # the results do not depend on it
