"""The failure causes and placement offsets of a policy study's rows (lerobot_ff.experiments.failures):
the record fields, the row summaries and their table, the study's Table II and the figure."""

from __future__ import annotations

import pytest

from lerobot_ff.experiments.failures import failures_table, summarise_failures, trial_fields
from lerobot_ff.experiments.plots import CAPTURE_MM
from lerobot_ff.experiments.policy_study import summarise_study, table_ii
from lerobot_ff.experiments.results import results_document, write_results
from lerobot_ff.sim.placement import CAUSES, capture_m
from tests.helpers.sim import hole_at
from tests.helpers.study import study_records

# per row: (cause, offset m or None) of each trial
TRIALS = {
    "position": [
        ("success", 0.0004),
        ("placed_off_axis", 0.0025),
        ("placed_off_axis", 0.004),
        ("never_grasped", None),
    ],
    "finite_difference": [("success", 0.0002), ("jammed", 0.001), ("force_stop", 0.0012), ("timeout", None)],
}


def records_with_causes() -> list[dict]:
    times = {
        row: [6.0 if cause == "success" else None for cause, _ in trials] for row, trials in TRIALS.items()
    }
    records = study_records(times)
    for record, (cause, offset) in zip(
        records, [t for trials in TRIALS.values() for t in trials], strict=True
    ):
        placement = None if offset is None else {
            "offset_m": offset, "offset_xy_m": [offset, 0.0], "tilt_rad": 0.002, "yaw_rad": 0.0,
            "time_s": 4.0, "within_capture": offset <= 0.0015,
        }  # fmt: skip
        outcome = {
            "cause": cause,
            "cube_lifted": cause != "never_grasped",
            "cube_held": False,
            "placement": placement,
        }
        record.update(trial_fields(outcome))
    return records


def test_a_rows_causes_add_up_to_its_trials_and_its_offsets_have_quartiles():
    records = records_with_causes()
    position = summarise_failures([r for r in records if r["controller"] == "position"])
    assert list(position["causes"]) == list(CAUSES)
    assert position["causes"] == {
        **dict.fromkeys(CAUSES, 0),
        "success": 1,
        "placed_off_axis": 2,
        "never_grasped": 1,
    }
    assert position["attempts"] == 3 and position["within_capture"] == 1
    assert position["placement_offset_quartiles_m"] == pytest.approx([0.00145, 0.0025, 0.00325])
    assert position["placement_tilt_median_rad"] == pytest.approx(0.002)


def test_a_row_with_causes_missing_unknown_or_contradicting_success_is_refused():
    records = [r for r in records_with_causes() if r["controller"] == "position"]
    assert summarise_failures([{**r, "cause": None} for r in records]) is None  # a file from before the probe
    with pytest.raises(ValueError, match="have no cause"):
        summarise_failures([{**records[0], "cause": None}, *records[1:]])
    with pytest.raises(ValueError, match="unknown failure causes"):
        summarise_failures([{**records[0], "cause": "gremlins"}, *records[1:]])
    with pytest.raises(ValueError, match="disagree"):
        summarise_failures([{**records[0], "success": False}, *records[1:]])


def test_table_ii_adds_the_causes_and_placements_per_row_and_checks_their_sum():
    summaries = summarise_study(records_with_causes())
    table = table_ii(summaries)
    lines = {line.split("|")[1].strip(): line for line in table.splitlines() if line.startswith("| ")}
    fd = lines["finite-difference velocity FF"].split("|")
    # row | trials | success force stop never grasped off axis jammed dropped timeout | attempts | offsets ...
    assert [cell.strip() for cell in fd[2:11]] == ["4", "1", "1", "0", "0", "1", "0", "1", "3"]
    assert fd[11].strip() == "0.6 / 1.0 / 1.1" and fd[12].strip() == "3"
    summaries[0]["episodes"] += 1
    with pytest.raises(ValueError, match="causes add up to 4, not 5"):
        failures_table(summaries)
    old = summarise_study(study_records({"position": [7.0, None]}))  # records from before the probe
    assert old[0]["failures"] is None and failures_table(old) is None and "never grasped" not in table_ii(old)


def test_lerobot_ff_report_draws_success_against_placement(tmp_path):
    from lerobot_ff.experiments.report import report

    records = records_with_causes()
    path = write_results(
        results_document("policy_study_probe", {}, records, summarise_study(records)),
        tmp_path / "results.json",
    )
    document, files = report(path)
    assert files["success_by_placement"].stat().st_size > 0
    assert CAPTURE_MM == pytest.approx(
        capture_m(hole_at(0.15, 0.5)) * 1e3
    )  # the figure's line is the fixture's
    assert "placed off axis" in files["table"].read_text()
