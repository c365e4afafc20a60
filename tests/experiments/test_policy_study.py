"""The policy study (the lerobot_ff.experiments.policy_study package): its statistics, metrics, caching,
training command and report on synthetic records, and (slow) the quick preset end to end."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from lerobot_ff.experiments.policy_study.config import ROWS, PolicyStudyConfig, cached, mark_done, stage_key
from lerobot_ff.experiments.policy_study.rollout import velocity_jumps
from lerobot_ff.experiments.policy_study.table import PAPER_TABLE_II, summarise_study, table_ii
from lerobot_ff.experiments.policy_study.training import train_command
from lerobot_ff.experiments.results import results_document, write_results

REPO = Path(__file__).resolve().parents[2]


def study_records(times: dict[str, list[float | None]]) -> list[dict]:
    """Trial records of the rows in ``times`` (None: a failed trial), as rollouts write them."""
    records = []
    for row, values in times.items():
        for seed, value in enumerate(values):
            records.append(
                {
                    "index": len(records),
                    "controller": row,
                    "welch_alternative": ROWS[row].welch_alternative,
                    "rate_hz": 15.0,
                    "stiffness_n_per_m": 500.0,
                    "mass_kg": 5.0,
                    "seed": seed,
                    "timeout_s": 20.0,
                    "success": value is not None,
                    "completion_time_s": value,
                    "transfer_rms_error_m": 0.002,
                    "insertion_force_peak_n": 10.0 + seed,
                    "seam_velocity_jump_mean_mps": 0.05 if row != "spline_velocity" else 0.001,
                    "interior_velocity_jump_mean_mps": 0.01,
                    "sim_time_s": value or 20.0,
                }
            )
    return records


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
    assert command[1:3] == ["-m", "lerobot.scripts.lerobot_train"]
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


@pytest.mark.slow
def test_the_quick_preset_runs_the_pipeline_end_to_end_and_caches_its_stages(tmp_path):
    """Recording, conversion, three lerobot-train runs, rollouts of every row, the report; then a
    re-run that takes the datasets and checkpoints from the cache."""
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), env.get("PYTHONPATH", "")])

    def run(out: str) -> dict:
        command = [
            sys.executable, "-m", "lerobot_ff.experiments.policy_study",
            "--config-dir", str(REPO / "configs" / "experiments"), "--config-name", "policy_study_quick",
            f"hydra.run.dir={tmp_path / out}", f"cache_dir={tmp_path / 'cache'}", "progress=false",
        ]  # fmt: skip
        done = subprocess.run(command, capture_output=True, text=True, env=env, timeout=600, cwd=tmp_path)
        assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
        return json.loads((tmp_path / out / "results.json").read_text())

    first = run("first")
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

    second = run("second")
    assert second["run"]["datasets_from_cache"] and second["run"]["policies_trained"] == []
    assert [e["seed"] for e in second["episodes"]] == [e["seed"] for e in first["episodes"]]
