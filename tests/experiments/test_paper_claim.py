"""The paper's teleoperation claim, in lock-step simulation with the scripted operator.

At the same compliance (K = 500 N/m) and a 15 Hz reference rate, velocity feedforward by finite
differences lets the operator finish in at most three quarters of the position-only baseline's
mean time, both succeeding at least 90 % of the time, without pressing harder on the fixture
(insertion force peak at most 10 % above the baseline's); and the spline reference with
acceleration feedforward tracks best of all during the transfer phase.

Cost: 4 controllers x 20 seeds of about 7-10 s simulated each; lock-step runs at about 8-10x real
time on a 2-core machine (0.55-0.9 s per episode), so the test takes about 45 s in one process;
it runs them on two spawned workers (each imports LeRobot once, about 4 CPU s), the results the
same as in one process (every episode is seeded by its config).

Measured (docs/EXPERIMENTS.md has the table): finite difference 6.80 s vs baseline 9.63 s (0.71),
100 % success each, force peak 10.1 N vs 16.0 N, transfer RMS 0.15 mm for spline + acceleration.
"""

from __future__ import annotations

import pytest

from lerobot_ff.experiments.batch import run_episodes
from lerobot_ff.experiments.episode import CONTROLLERS, EpisodeConfig, run_episode
from lerobot_ff.experiments.stats import format_table, summarise

SEEDS = 20
RATE_HZ = 15.0
STIFFNESS_N_PER_M = 500.0
TIMEOUT_S = 20.0  # the paper's cut-off


@pytest.fixture(scope="module")
def summary() -> tuple[dict[str, dict], str]:
    configs = [
        EpisodeConfig(
            controller=controller,
            rate_hz=RATE_HZ,
            stiffness_n_per_m=STIFFNESS_N_PER_M,
            seed=seed,
            timeout_s=TIMEOUT_S,
        )
        for seed in range(SEEDS)
        for controller in CONTROLLERS
    ]
    results = [result.to_dict() for result in run_episodes(configs, progress=False, workers=2)]
    # the workers give what this process gives (each episode is seeded by its config): two of them again here
    for index in (0, len(configs) - 1):
        again = run_episode(configs[index]).to_dict()
        assert {**again, "wall_time_s": None} == {**results[index], "wall_time_s": None}, index
    summaries = summarise(results)
    return {s["controller"]: s for s in summaries}, format_table(summaries)


@pytest.mark.slow
def test_baseline_and_finite_difference_both_succeed(summary):
    by_controller, table = summary
    assert by_controller["position"]["success_rate"] >= 0.9, table
    assert by_controller["finite_difference"]["success_rate"] >= 0.9, table


@pytest.mark.slow
def test_finite_difference_feedforward_takes_at_most_three_quarters_of_the_baselines_time(summary):
    by_controller, table = summary
    base, fd = by_controller["position"], by_controller["finite_difference"]
    assert fd["completion_mean_s"] <= 0.75 * base["completion_mean_s"], table


@pytest.mark.slow
def test_finite_difference_feedforward_presses_no_harder_on_the_fixture(summary):
    by_controller, table = summary
    base, fd = by_controller["position"], by_controller["finite_difference"]
    assert fd["force_peak_mean_n"] <= 1.10 * base["force_peak_mean_n"], table


@pytest.mark.slow
def test_spline_with_acceleration_feedforward_tracks_the_transfer_best(summary):
    by_controller, table = summary
    rms = {name: s["transfer_rms_mean_m"] for name, s in by_controller.items()}
    assert min(rms, key=rms.get) == "spline_acceleration", table
