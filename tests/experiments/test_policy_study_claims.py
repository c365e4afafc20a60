"""The policy study's claims, checked on the full study's results (docs/policy_study/results.json,
written by ``python -m lerobot_ff.experiments.policy_study --config-dir configs/experiments
--config-name policy_study``; regenerate the file to re-check). What the physics and the paper
lead us to expect: the finite-difference policy is faster than the baseline (one-tailed Welch
p < 0.05), the ablation slower (p < 0.05), every row succeeds at least 80 % of the time.
A claim that does not hold stays here as a strict expected failure with the measured numbers."""

from __future__ import annotations

from pathlib import Path

import pytest

from lerobot_ff.experiments.policy_study import STUDY_EPISODE_KEYS, summarise_study, table_ii
from lerobot_ff.experiments.results import load_results

RESULTS = Path(__file__).resolve().parents[2] / "docs" / "policy_study" / "results.json"


@pytest.fixture(scope="module")
def rows() -> tuple[dict[str, dict], str]:
    document, _ = load_results(RESULTS, STUDY_EPISODE_KEYS, summarise_study)
    return {s["controller"]: s for s in document["summary"]}, table_ii(document["summary"])


# Measured by the full study of docs/EXPERIMENTS.md (50 demonstrations per dataset, ACT d=128 without
# VAE, 8000 steps of batch 16 with AdamW 3e-4 and cosine decay, 50 trials per row): 4 / 4 / 3 / 4 / 0
# successes of 50 (baseline / FD / spline / spline+acc / ablation). The policies hold the cube
# several mm off the axis of a hole with 0.5 mm a side (docs/EXPERIMENTS.md, "Why the policies
# fail"); longer training, other learning rates, a wider model and re-planning every frame did not
# change that. With the earlier constant-lr preset: baseline 2/50, every other row 0/50.
UNDERTRAINED = (
    "measured: 4 / 4 / 3 / 4 / 0 successes of 50 (baseline / FD / spline / spline+acc / ablation); "
    "the policies place the cube several mm off the axis of a hole with 0.5 mm a side (docs/EXPERIMENTS.md)"
)


def test_the_finite_difference_policy_is_faster_than_the_baseline(rows):
    """Holds in the committed run (6.95 vs 8.27 s, t -3.79, p 0.008), on 4 successes per row: a run
    with the same settings on the earlier recordings had FD succeed once (docs/EXPERIMENTS.md)."""
    by_row, table = rows
    p = by_row["finite_difference"]["welch_p_vs_baseline"]
    assert p is not None and p < 0.05, table


@pytest.mark.xfail(strict=True, reason=UNDERTRAINED)
def test_the_ablation_is_slower_than_the_baseline(rows):
    by_row, table = rows
    assert by_row["ablation"]["welch_alternative"] == "greater"
    p = by_row["ablation"]["welch_p_vs_baseline"]
    assert p is not None and p < 0.05, table


@pytest.mark.xfail(strict=True, reason=UNDERTRAINED)
def test_every_row_succeeds_at_least_80_percent_of_its_trials(rows):
    by_row, table = rows
    assert all(s["success_rate"] >= 0.8 for s in by_row.values()), table


def test_the_full_study_ran_every_row_50_times_on_one_list_of_seeds(rows):
    by_row, table = rows
    assert list(by_row) == [
        "position",
        "finite_difference",
        "spline_velocity",
        "spline_acceleration",
        "ablation",
    ]
    assert all(s["episodes"] >= 50 for s in by_row.values()), table
    document, _ = load_results(RESULTS, STUDY_EPISODE_KEYS, summarise_study)
    seeds = {row: sorted(e["seed"] for e in document["episodes"] if e["controller"] == row) for row in by_row}
    assert len({tuple(s) for s in seeds.values()}) == 1
