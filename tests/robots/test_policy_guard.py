"""The policy guard: ``check_policy_matches`` compares a checkpoint's provenance with ``ur_ff``'s config.

The provenance is what a policy carries (``lerobot_ff.policy_provenance.policy_provenance`` of a
dataset's sidecar): ``recording`` as ``ur_ff`` writes it (``recording_settings``) and, for a
converted dataset, the spline's ``action_space`` and ``knot_spacing_s``.
"""

import logging

import pytest

from lerobot_ff.robots.ur_ff import UrFfConfig
from lerobot_ff.robots.ur_ff.policy_guard import OPT_IN, PolicyMismatchError, check_policy_matches
from lerobot_ff.robots.ur_ff.recording import record_episode, recording_settings

FPS = 15.0  # Hz


def robot_config(mode: str, fps: float = FPS, **overrides) -> UrFfConfig:
    return UrFfConfig(backend="mujoco", reference_mode=mode, action_fps=fps, **overrides)


def recorded(mode: str, fps: float = FPS, **overrides) -> dict:
    """The provenance of a policy trained on a dataset ``ur_ff`` recorded in ``mode``."""
    action_space = "bspline" if mode == "spline" else "pose"
    recording = recording_settings(robot_config(mode, fps, **overrides))
    return {"action_space": action_space, "recording": recording, "dataset": {"repo_id": "local/demos"}}


def converted(mode: str, fps: float = FPS) -> dict:
    """... on that recording converted to the spline action space (``lerobot-ff convert``)."""
    return {**recorded(mode, fps), "action_space": "bspline", "knot_spacing_s": 1.0 / fps, "lookahead": 2}


@pytest.mark.parametrize(
    "provenance, robot",
    [
        (recorded("finite_difference"), robot_config("finite_difference")),
        (recorded("position"), robot_config("position")),
        (converted("finite_difference"), robot_config("spline")),  # record -> convert -> spline rollout
        (recorded("spline"), robot_config("spline")),
        # The hardware workflow: a leader arm streams samples; the policy runs on pose targets.
        (recorded("stream", 30.0), robot_config("finite_difference", 30.0)),
    ],
    ids=["fd", "position", "converted_to_spline", "spline", "stream_to_fd"],
)
def test_a_matched_policy_runs_without_a_note(provenance, robot):
    assert check_policy_matches(robot, provenance) == []


@pytest.mark.parametrize(
    "provenance, robot, policy_side, robot_side",
    [
        (
            converted("finite_difference"),
            robot_config("finite_difference"),
            "bspline actions",
            "pose actions",
        ),
        (recorded("finite_difference"), robot_config("spline"), "pose actions", "bspline actions"),
        # The paper's ablation: trained on feedforward demonstrations, rolled out position-only ...
        (
            recorded("finite_difference"),
            robot_config("position"),
            "with velocity feedforward",
            "position-only",
        ),
        # ... and the reverse.
        (
            recorded("position"),
            robot_config("finite_difference"),
            "position-only",
            "with velocity feedforward",
        ),
        (recorded("finite_difference", 15.0), robot_config("finite_difference", 30.0), "15 Hz", "30 Hz"),
        (converted("finite_difference", 15.0), robot_config("spline", 30.0), "15 Hz", "30 Hz"),
        (recorded("finite_difference"), robot_config("stream"), "pose actions", "'stream'"),
    ],
    ids=[
        "bspline_to_fd",
        "pose_to_spline",
        "ff_to_position",
        "position_to_ff",
        "fd_rate",
        "knot_rate",
        "stream",
    ],
)
def test_a_mismatched_policy_is_refused_naming_both_sides(provenance, robot, policy_side, robot_side):
    with pytest.raises(PolicyMismatchError) as refusal:
        check_policy_matches(robot, provenance)
    message = str(refusal.value)
    assert policy_side in message and robot_side in message, message
    assert "local/demos" in message and OPT_IN in message


def test_the_ablation_flag_runs_a_mismatched_policy_and_says_what_differs():
    robot = robot_config("position", allow_mismatched_policy=True)
    notes = check_policy_matches(robot, recorded("finite_difference"))
    (note,) = notes
    assert note.startswith("running a mismatched policy (allow_mismatched_policy)")
    assert "with velocity feedforward" in note and "position-only" in note


def test_controller_settings_that_keep_the_actions_meaning_are_noted_not_refused():
    provenance = recorded("finite_difference", interpolation="hold", stiffness_translation=400.0)
    notes = check_policy_matches(robot_config("finite_difference"), provenance)
    assert sorted(notes) == [
        "interpolation: recorded with 'hold', this robot has 'linear'",
        "stiffness_translation: recorded with 400.0, this robot has 800.0",
    ]


def test_episodes_recorded_with_other_settings_are_noted():
    provenance = recorded("finite_difference")
    provenance["recording"]["other_settings"] = {"3": recording_settings(robot_config("position"))}
    (note,) = check_policy_matches(robot_config("finite_difference"), provenance)
    assert "episodes ['3']" in note


def test_a_policy_without_provenance_runs_with_a_note():
    """Foreign data (no sidecar): nothing to check against, so it is not refused (docs/running-a-ur.md, *Policy guard*)."""
    (note,) = check_policy_matches(robot_config("spline"), None)
    assert "carries no lerobot-ff provenance" in note
    # A converted foreign dataset: the action space is still checked.
    with pytest.raises(PolicyMismatchError, match="bspline actions"):
        check_policy_matches(
            robot_config("finite_difference"), {"action_space": "bspline", "knot_spacing_s": 0.1}
        )
    notes = check_policy_matches(
        robot_config("spline", 10.0), {"action_space": "bspline", "knot_spacing_s": 0.1}
    )
    assert notes == ["the controller that recorded the policy's demonstrations is unknown"]


def test_a_resumed_recording_with_other_settings_keeps_the_first_and_lists_the_rest(tmp_path, caplog):
    from lerobot_ff.datasets import read_provenance

    (tmp_path / "meta").mkdir()
    (tmp_path / "meta" / "info.json").write_text("{}")
    first, other = (
        recording_settings(robot_config("finite_difference")),
        recording_settings(robot_config("position")),
    )
    record_episode(tmp_path, first, 0)
    record_episode(tmp_path, first, 1)
    with caplog.at_level(logging.WARNING):
        record_episode(tmp_path, other, 2)
    assert "episode 2" in caplog.text and "velocity_feedforward" in caplog.text
    record_episode(tmp_path, first, 1)  # saved again (a rewrite): listed once
    provenance = read_provenance(tmp_path)
    assert provenance["action_space"] == "pose"
    assert provenance["recording"] == {**first, "episodes": [0, 1], "other_settings": {"2": other}}
