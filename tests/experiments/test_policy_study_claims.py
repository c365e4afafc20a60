"""The policy study's claims, checked on the full study's results (docs/policy_study/results.json,
written by ``python -m lerobot_ff.experiments.policy_study --config-dir configs/experiments
--config-name policy_study``; regenerate the file to re-check), and on the same study trained with
another seed (docs/policy_study/train_seed_1001/, the same command with ``train_seed=1001``). What the physics and the paper
lead us to expect: the finite-difference policy is faster than the baseline (one-tailed Welch
p < 0.05), the ablation slower (p < 0.05), every row succeeds at least 80 % of the time.
A claim that does not hold stays here as a strict expected failure with the measured numbers."""

from __future__ import annotations

from pathlib import Path

import pytest

from lerobot_ff.experiments.policy_study.table import STUDY_EPISODE_KEYS, summarise_study, table_ii
from lerobot_ff.experiments.results import load_results

STUDY_DIR = Path(__file__).resolve().parents[2] / "docs" / "policy_study"
STUDIES = {
    "train_seed_1000": STUDY_DIR / "results.json",
    "train_seed_1001": STUDY_DIR / "train_seed_1001" / "results.json",
}


def read_study(name: str) -> dict:
    document, _ = load_results(STUDIES[name], STUDY_EPISODE_KEYS, summarise_study)
    return document


@pytest.fixture(scope="module", params=list(STUDIES))
def study(request) -> tuple[dict, dict[str, dict], str]:
    """(results document, {row: summary}, Table II as text) of one full study."""
    document = read_study(request.param)
    return document, {s["controller"]: s for s in document["summary"]}, table_ii(document["summary"])


# Measured by the full study of docs/EXPERIMENTS.md from an empty cache (50 demonstrations per dataset
# by an operator that misjudges the cube by 1.5 mm and searches after a jam, each with exactly its
# frames, ACT d=128 without VAE with the environment state normalised, 8000 steps of batch 16 with
# AdamW 3e-4 and cosine decay, 200 trials per row): 21 / 17 / 21 / 29 / 19 successes of 200
# (baseline / FD / spline / spline+acc / ablation) with training seed 1000, 10 / 26 / 42 / 37 / 34
# with seed 1001. The policies mostly fail to get the cube into a hole with 0.5 mm a side
# (docs/EXPERIMENTS.md, "Why the policies fail"). Two earlier runs of the same settings, whose
# recordings differed by a few wall-clock tail frames: 23 / 12 / 30 / 32 / 13 and 12 / 27 / 40 / 42 / 35.
UNDERTRAINED = (
    "measured: 21 / 17 / 21 / 29 / 19 successes of 200 with training seed 1000, 10 / 26 / 42 / 37 / 34 "
    "with seed 1001 (baseline / FD / spline / spline+acc / ablation; 23 / 12 / 30 / 32 / 13 and "
    "12 / 27 / 40 / 42 / 35 with two earlier sets of policies); the policies rarely get the cube into a "
    "hole with 0.5 mm a side (docs/EXPERIMENTS.md)"
)
ABLATION_NOT_SLOWER = (
    "measured: seed 1000: ablation 10.35 s (var 17.3, N 19) vs baseline 9.46 s (var 4.4, N 21), t 0.84, "
    "one-tailed p (increase) 0.20, slower on average, not significantly; seed 1001: 8.19 s (N 34) vs "
    "10.37 s (N 10), faster (p 0.98); two earlier sets of policies: p 0.39, and 8.82 vs 12.32 s, faster"
)


def test_the_finite_difference_policy_is_faster_than_the_baseline(study):
    """Holds: FD 7.46 s (N 17) vs baseline 9.46 s (N 21), t -2.03, one-tailed p 0.027 with training seed
    1000; 6.51 s (N 26) vs 10.37 s (N 10), p 0.0007 with seed 1001 (two earlier sets of policies: p
    0.0024 and 0.00015; at 50 trials per row one missed, p 0.085)."""
    _, by_row, table = study
    p = by_row["finite_difference"]["welch_p_vs_baseline"]
    assert p is not None and p < 0.05, table


@pytest.mark.xfail(strict=True, reason=ABLATION_NOT_SLOWER)
def test_the_ablation_is_slower_than_the_baseline(study):
    _, by_row, table = study
    assert by_row["ablation"]["welch_alternative"] == "greater"
    p = by_row["ablation"]["welch_p_vs_baseline"]
    assert p is not None and p < 0.05, table


@pytest.mark.xfail(strict=True, reason=UNDERTRAINED)
def test_every_row_succeeds_at_least_80_percent_of_its_trials(study):
    _, by_row, table = study
    assert all(s["success_rate"] >= 0.8 for s in by_row.values()), table


def test_the_full_study_ran_every_row_at_least_50_times_on_one_list_of_seeds(study):
    document, by_row, table = study
    assert list(by_row) == [
        "position",
        "finite_difference",
        "spline_velocity",
        "spline_acceleration",
        "ablation",
    ]
    assert all(s["episodes"] >= 50 for s in by_row.values()), table
    seeds = {row: sorted(e["seed"] for e in document["episodes"] if e["controller"] == row) for row in by_row}
    assert len({tuple(s) for s in seeds.values()}) == 1


def test_the_second_training_seed_differs_from_the_committed_study_in_that_alone():
    """Same demonstrations, training, rollout seeds: only ``train_seed``, so the two tell the
    training's spread apart from everything else."""
    committed, other = (read_study(name)["settings"] for name in STUDIES)
    assert (committed["train_seed"], other["train_seed"]) == (1000, 1001)
    assert {**committed, "train_seed": None} == {**other, "train_seed": None}
