"""The policy study's claims, checked on each committed full study, one per training seed.

``docs/policy_study/results.json`` is the committed study (``python -m lerobot_ff.experiments.policy_study
--config-dir configs/experiments --config-name policy_study``: 72 epochs, training seed 1000),
``docs/policy_study/train_seed_1001/`` the same command with ``train_seed=1001`` (both pooled in
``docs/policy_study/pooled/``: ``lerobot-ff report`` of the two files); the two studies at 12
epochs that it replaced are in ``docs/policy_study/epochs12/`` (seeds 1000 and 1001). Regenerate a file to
re-check it. The claims (issue 23's targets and the paper's directions): the finite-difference policy
is faster than the baseline (one-tailed Welch p < 0.05), the ablation slower (p < 0.05), the spline
policy (velocity feedforward) succeeds in at least 80 % of its trials by 20 s and the baseline, the
finite-difference and the spline + acceleration rows in at least 60 %. A claim that does not hold for
a study stays a strict expected failure of that study with its measured numbers.
"""

from __future__ import annotations

import functools
from pathlib import Path

import pytest

from lerobot_ff.experiments.policy_study.seeds import pooled_rows
from lerobot_ff.experiments.policy_study.table import STUDY_EPISODE_KEYS, summarise_study, table_ii
from lerobot_ff.experiments.results import load_results

STUDY_DIR = Path(__file__).resolve().parents[2] / "docs" / "policy_study"
STUDIES = {
    "epochs72_seed1000": STUDY_DIR / "results.json",
    "epochs72_seed1001": STUDY_DIR / "train_seed_1001" / "results.json",
    "epochs12_seed1000": STUDY_DIR / "epochs12" / "results.json",
    "epochs12_seed1001": STUDY_DIR / "epochs12" / "train_seed_1001" / "results.json",
}
# the pairs of studies that differ in their training seed alone, and pooled (the seed as a block)
SEED_PAIRS = [("epochs72_seed1000", "epochs72_seed1001"), ("epochs12_seed1000", "epochs12_seed1001")]
POOLS = {
    "epochs72_pooled": ("epochs72_seed1000", "epochs72_seed1001"),
    "epochs12_pooled": ("epochs12_seed1000", "epochs12_seed1001"),
}

# (study, claim) -> the measured numbers of a claim that does not hold for that study
FAILS = {
    ("epochs72_seed1001", "ablation_slower"): (
        "measured: ablation 8.83 s (var 11.9, N 6) vs baseline 9.68 s (var 2.2, N 30): faster (p 0.71)"
    ),
    ("epochs72_seed1001", "success_targets"): (
        "measured: 30 / 28 / 56 / 27 / 6 successes of 200 (15 / 14 / 28 / 14 / 3 %) against 80 % for the "
        "spline row and 60 % for the others"
    ),
    ("epochs72_pooled", "ablation_slower"): (
        "measured: ablation minus baseline +0.68 s (seed 1000) and -0.84 s (seed 1001), pooled +0.43 ± 0.58 s, "
        "z 0.75, one-tailed p (increase) 0.23"
    ),
    ("epochs72_pooled", "success_targets"): "measured: pooled success 16 / 21 / 27 / 14 / 9 % of 400",
    ("epochs72_seed1000", "ablation_slower"): (
        "measured: ablation 10.32 s (var 7.58, N 31) vs baseline 9.63 s (var 5.68, N 36), t 1.08, one-tailed "
        "p (increase) 0.14: slower on average, not significantly"
    ),
    ("epochs72_seed1000", "success_targets"): (
        "measured: 36 / 56 / 53 / 31 / 31 successes of 200 (18 / 28 / 26 / 16 / 16 %; baseline / FD / spline / "
        "spline+acc / ablation) against 80 % for the spline row and 60 % for the others: 141-144 trials per "
        "row placed off axis, first attempts a median 3.4-4.9 mm from it (docs/EXPERIMENTS.md)"
    ),
    ("epochs12_seed1000", "ablation_slower"): (
        "measured: ablation 10.35 s (var 17.3, N 19) vs baseline 9.46 s (var 4.4, N 21), t 0.84, one-tailed "
        "p (increase) 0.20: slower on average, not significantly"
    ),
    (
        "epochs12_seed1001",
        "ablation_slower",
    ): "measured: ablation 8.19 s (N 34) vs baseline 10.37 s (N 10): faster (p 0.98)",
    ("epochs12_seed1000", "success_targets"): (
        "measured: 21 / 17 / 21 / 29 / 19 successes of 200 (baseline / FD / spline / spline+acc / ablation): "
        "the policies rarely get the cube into a hole with 0.5 mm a side (docs/EXPERIMENTS.md)"
    ),
    ("epochs12_seed1001", "success_targets"): "measured: 10 / 26 / 42 / 37 / 34 successes of 200",
    ("epochs12_pooled", "ablation_slower"): (
        "measured: ablation minus baseline +0.89 s (seed 1000) and -2.17 s (seed 1001), pooled -0.89 ± 0.69 s, "
        "z -1.29, one-tailed p (increase) 0.90"
    ),
    ("epochs12_pooled", "success_targets"): "measured: pooled success 8 / 11 / 16 / 16 / 13 % of 400",
}
SUCCESS_TARGETS = {
    "spline_velocity": 0.8,
    "position": 0.6,
    "finite_difference": 0.6,
    "spline_acceleration": 0.6,
}


@functools.cache
def read_study(name: str) -> dict:
    document, _ = load_results(STUDIES[name], STUDY_EPISODE_KEYS, summarise_study)
    return document


def studies(claim: str, names=STUDIES) -> list:
    """Every study (or pool), as a strict expected failure where the claim does not hold for it."""
    return [
        pytest.param(
            name,
            id=name,
            marks=[pytest.mark.xfail(strict=True, reason=FAILS[name, claim])]
            if (name, claim) in FAILS
            else [],
        )
        for name in names
    ]


def pooled(name: str) -> dict[str, dict]:
    """{row: pooled row} of a pool of studies (:func:`~lerobot_ff.experiments.policy_study.seeds.pooled_rows`)."""
    return {row["controller"]: row for row in pooled_rows([read_study(study) for study in POOLS[name]])}


def rows(name: str) -> tuple[dict[str, dict], str]:
    """({row: summary}, Table II as text) of one study."""
    summary = read_study(name)["summary"]
    return {s["controller"]: s for s in summary}, table_ii(summary)


@pytest.mark.parametrize("name", studies("finite_difference_faster"))
def test_the_finite_difference_policy_is_faster_than_the_baseline(name):
    by_row, table = rows(name)
    p = by_row["finite_difference"]["welch_p_vs_baseline"]
    assert p is not None and p < 0.05, table


@pytest.mark.parametrize("name", studies("ablation_slower"))
def test_the_ablation_is_slower_than_the_baseline(name):
    by_row, table = rows(name)
    assert by_row["ablation"]["welch_alternative"] == "greater"
    p = by_row["ablation"]["welch_p_vs_baseline"]
    assert p is not None and p < 0.05, table


@pytest.mark.parametrize("name", studies("success_targets"))
def test_the_spline_policy_succeeds_80_percent_and_the_other_rows_60(name):
    by_row, table = rows(name)
    assert all(by_row[row]["success_rate"] >= target for row, target in SUCCESS_TARGETS.items()), table


@pytest.mark.parametrize("name", list(STUDIES))
def test_the_full_study_ran_every_row_at_least_50_times_on_one_list_of_seeds(name):
    document = read_study(name)
    by_row, table = rows(name)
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


@pytest.mark.parametrize(("committed", "other"), SEED_PAIRS)
def test_a_second_training_seed_differs_from_its_study_in_that_alone(committed, other):
    """Same demonstrations, training, rollout seeds: only ``train_seed``, so the two tell the
    training's spread apart from everything else."""
    first, second = read_study(committed)["settings"], read_study(other)["settings"]
    assert (first["train_seed"], second["train_seed"]) == (1000, 1001)
    assert {**first, "train_seed": None} == {**second, "train_seed": None}


@pytest.mark.parametrize("name", studies("finite_difference_faster", POOLS))
def test_pooled_over_seeds_the_finite_difference_policy_is_faster(name):
    row = pooled(name)["finite_difference"]
    assert row["welch_alternative"] == "less" and row["p"] is not None and row["p"] < 0.05, row


@pytest.mark.parametrize("name", studies("ablation_slower", POOLS))
def test_pooled_over_seeds_the_ablation_is_slower(name):
    row = pooled(name)["ablation"]
    assert row["welch_alternative"] == "greater" and row["p"] is not None and row["p"] < 0.05, row


@pytest.mark.parametrize("name", studies("success_targets", POOLS))
def test_pooled_over_seeds_the_rows_reach_their_success_targets(name):
    rows = pooled(name)
    assert all(rows[row]["success_rate"] >= target for row, target in SUCCESS_TARGETS.items()), rows
