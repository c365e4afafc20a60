"""Statistics, results files, plots and the report command, on synthetic episode records."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import stats

from lerobot_ff.cli import main as cli_main
from lerobot_ff.experiments.plots import plot_all, plot_tracking_traces
from lerobot_ff.experiments.results import read_results, write_results
from lerobot_ff.experiments.stats import format_table, summarise, welch_test

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def record(
    controller: str, seed: int, time_s: float | None, rms_m: float = 0.01, force_n: float = 1.0
) -> dict:
    return {
        "controller": controller,
        "rate_hz": 15.0,
        "stiffness_n_per_m": 500.0,
        "mass_kg": 5.0,
        "seed": seed,
        "timeout_s": 20.0,
        "success": time_s is not None,
        "completion_time_s": time_s,
        "transfer_rms_error_m": rms_m,
        "transfer_duration_s": 1.0,
        "insertion_force_peak_n": force_n,
        "sim_time_s": 20.0 if time_s is None else time_s,
        "wall_time_s": 1.0,
        "phases": [[0.0, "approach"]],
        "error": None,
    }


BASE_TIMES = [8.0, 9.0, 10.0, 8.5, None]  # one failure
FD_TIMES = [6.0, 6.5, 7.0, 6.2, 6.4]


@pytest.fixture
def records() -> list[dict]:
    return [record("position", i, t, rms_m=0.05, force_n=2.0) for i, t in enumerate(BASE_TIMES)] + [
        record("finite_difference", i, t, rms_m=0.006, force_n=3.0) for i, t in enumerate(FD_TIMES)
    ]


def test_welch_is_scipys_one_tailed_unequal_variance_test():
    rng = np.random.default_rng(1)
    a, b = rng.normal(6, 1, 20), rng.normal(8, 2, 15)
    t, p = welch_test(a, b, "less")
    reference = stats.ttest_ind(a, b, equal_var=False)
    assert t == pytest.approx(reference.statistic)
    assert p == pytest.approx(reference.pvalue / 2)  # one tail of a negative t
    assert np.isnan(welch_test(a[:1], b, "less")[0])


def test_summary_counts_successes_and_tests_against_the_baseline(records):
    base, fd = summarise(records)
    assert base["controller"] == "position" and fd["controller"] == "finite_difference"
    assert base["episodes"] == 5 and base["successes"] == 4 and base["success_rate"] == 0.8
    assert base["completion_mean_s"] == pytest.approx(np.mean([8.0, 9.0, 10.0, 8.5]))
    assert base["completion_std_s"] == pytest.approx(np.std([8.0, 9.0, 10.0, 8.5], ddof=1))
    assert base["welch_p_vs_baseline"] is None
    t, p = welch_test(np.array(FD_TIMES), np.array([8.0, 9.0, 10.0, 8.5]), "less")
    assert fd["welch_t_vs_baseline"] == pytest.approx(t) and fd["welch_p_vs_baseline"] == pytest.approx(p)
    assert fd["transfer_rms_mean_m"] == pytest.approx(0.006) and fd["force_peak_max_n"] == 3.0
    table = format_table([base, fd])
    assert "position only (baseline)" in table and "finite-difference velocity FF" in table
    assert "80%" in table and "50.00" in table  # success rate, RMS in mm


def test_results_round_trip_and_bad_files(tmp_path, records):
    path = write_results({"experiment": "t", "episodes": records}, tmp_path / "r" / "results.json")
    assert read_results(path)["episodes"] == records
    with pytest.raises(ValueError, match="no results file"):
        read_results(tmp_path / "missing.json")
    (tmp_path / "junk.json").write_text("{not json")
    with pytest.raises(ValueError, match="is not JSON"):
        read_results(tmp_path / "junk.json")
    broken = [dict(records[0])]
    del broken[0]["insertion_force_peak_n"]
    (tmp_path / "broken.json").write_text(json.dumps({"episodes": broken}))
    with pytest.raises(ValueError, match="episode 0 lacks \\['insertion_force_peak_n'\\]"):
        read_results(tmp_path / "broken.json")


def trace(controller: str) -> dict:
    t = np.linspace(0, 4, 200)
    x_d = np.stack([np.clip(t - 1, 0, 1) * 0.3, np.zeros_like(t), np.full_like(t, 0.2)], axis=1)
    return {
        "controller": controller,
        "rate_hz": 15.0,
        "stiffness_n_per_m": 500.0,
        "mass_kg": 5.0,
        "seed": 0,
        "t": t.tolist(),
        "x_d": x_d.tolist(),
        "x": (x_d - [0.01, 0, 0]).tolist(),
        "transfer": [[1.0, 2.2]],
    }


def test_plots_are_pngs(tmp_path, records):
    document = {"episodes": records, "traces": [trace("position"), trace("finite_difference")]}
    paths = plot_all(document, tmp_path)
    assert sorted(p.name for p in paths) == [
        "completion_times.png",
        "cumulative_success.png",
        "tracking_traces.png",
    ]
    for path in paths:
        assert path.read_bytes()[:8] == PNG_MAGIC and path.stat().st_size > 10_000
    with pytest.raises(ValueError, match="no traces"):
        plot_tracking_traces([], tmp_path / "x.png")


def test_report_command_prints_the_table_and_writes_plots(tmp_path, records, capsys):
    path = write_results({"episodes": records, "traces": []}, tmp_path / "results.json")
    assert cli_main(["report", str(path), "--output-dir", str(tmp_path / "plots")]) == 0
    out = capsys.readouterr().out
    assert "position only (baseline)" in out and "Welch" in out
    assert (tmp_path / "plots" / "cumulative_success.png").exists()
    assert cli_main(["report", str(tmp_path / "nope.json")]) == 2
    assert "no results file" in capsys.readouterr().out


def shard(records: list[dict], indices: list[int], total: int, selection: dict) -> dict:
    """A results document holding ``records`` at ``indices`` of an experiment of ``total`` episodes."""
    from lerobot_ff.experiments.results import results_document

    episodes = [{"index": index, **r} for index, r in zip(indices, records, strict=True)]
    return results_document(
        "t",
        {"seeds": 5},
        episodes,
        summarise(episodes),
        shard={"selection": selection, "episodes_total": total},
    )


def test_merge_orders_episodes_by_index_and_recomputes_the_summary(records):
    from lerobot_ff.experiments.results import merge_results

    base, fd = records[:5], records[5:]
    # Shards in any order, each with its own partial summary; the merge is the whole experiment's.
    merged = merge_results(
        [shard(fd, [1, 3, 5, 7, 9], 10, {"c": "fd"}), shard(base, [0, 2, 4, 6, 8], 10, {"c": "base"})]
    )
    assert [e["index"] for e in merged["episodes"]] == list(range(10))
    assert [e["controller"] for e in merged["episodes"][:2]] == ["position", "finite_difference"]
    assert merged["summary"] == summarise(records)
    assert merged["shard"] is None and merged["run"]["episodes_missing"] == 0
    assert [s["selection"] for s in merged["run"]["shards"]] == [{"c": "fd"}, {"c": "base"}]


def test_merge_refuses_shards_of_other_experiments_repeated_or_missing_episodes(records):
    from lerobot_ff.experiments.results import merge_results

    a, b = shard(records[:5], [0, 1, 2, 3, 4], 10, {}), shard(records[5:], [5, 6, 7, 8, 9], 10, {})
    other = {**b, "settings": {"seeds": 6}}
    with pytest.raises(ValueError, match="settings differ in \\['seeds'\\]"):
        merge_results([a, other], sources=["0/results.json", "1/results.json"])
    with pytest.raises(ValueError, match="experiment 'u'"):
        merge_results([a, {**b, "experiment": "u"}])
    with pytest.raises(ValueError, match="episode 4 is in both shard 0 and shard 1"):
        merge_results([a, shard(records[5:], [4, 6, 7, 8, 9], 10, {})])
    with pytest.raises(ValueError, match="1 of the experiment's 10 episodes are in no shard \\(indices 5\\)"):
        merge_results([a, shard(records[6:], [6, 7, 8, 9], 10, {})])
    with pytest.raises(ValueError, match="5 of the experiment's 10 .*\\(indices 0-4\\)"):
        merge_results([b])
    partial = merge_results([b], allow_incomplete=True)
    assert partial["run"]["episodes_missing"] == 5 and len(partial["episodes"]) == 5
    with pytest.raises(ValueError, match="no results"):
        merge_results([])


def test_report_merges_the_shards_of_a_multirun_directory(tmp_path, records, capsys):
    sweep = tmp_path / "multirun"
    write_results(
        shard(records[:5], [0, 2, 4, 6, 8], 10, {"controller": "position"}), sweep / "0" / "results.json"
    )
    write_results(shard(records[5:], [1, 3, 5, 7, 9], 10, {"controller": "fd"}), sweep / "1" / "results.json")
    assert cli_main(["report", str(sweep), "--no-plots"]) == 0
    assert "merged 2 shards (10 episodes) into" in capsys.readouterr().out
    merged = read_results(sweep / "results.json")
    assert merged["summary"] == summarise(records) and len(merged["episodes"]) == 10
    assert cli_main(["report", str(sweep), "--no-plots"]) == 0  # again: the merged file is not a shard
    (sweep / "1" / "results.json").unlink()
    assert cli_main(["report", str(sweep), "--no-plots"]) == 2
    assert "5 of the experiment's 10 episodes are in no shard" in capsys.readouterr().out
    assert cli_main(["report", str(sweep), "--no-plots", "--allow-incomplete"]) == 0
    assert "5 of the experiment's episodes missing" in capsys.readouterr().out
