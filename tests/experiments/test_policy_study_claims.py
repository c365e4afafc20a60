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
