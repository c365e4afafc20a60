"""The policy study over training seeds: the comparisons pooled with the seed as a block and the
cumulative-success bands, on the committed 12-epoch studies of seeds 1000 and 1001."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest
from scipy import stats

from lerobot_ff.cli import main as cli_main
from lerobot_ff.experiments.policy_study.seeds import (
    BANDS_FILE,
    POOLED_TABLE_FILE,
    check_seed_studies,
    pooled_rows,
)
from lerobot_ff.experiments.policy_study.table import STUDY_EPISODE_KEYS, summarise_study
from lerobot_ff.experiments.results import load_results

EPOCHS12 = Path(__file__).resolve().parents[2] / "docs" / "policy_study" / "epochs12"
FILES = (EPOCHS12 / "results.json", EPOCHS12 / "train_seed_1001" / "results.json")


@pytest.fixture(scope="module")
def documents() -> list[dict]:
    return [load_results(path, STUDY_EPISODE_KEYS, summarise_study)[0] for path in FILES]


def test_the_pooled_rows_keep_each_seeds_counts_and_weigh_its_difference(documents):
    rows = {row["controller"]: row for row in pooled_rows(documents)}
    summaries = [{s["controller"]: s for s in doc["summary"]} for doc in documents]
    for name, row in rows.items():
        assert row["successes"] == {
            1000: summaries[0][name]["successes"],
            1001: summaries[1][name]["successes"],
        }
        assert row["success_rate"] == sum(row["successes"].values()) / sum(row["trials"].values())
    assert rows["position"]["p"] is None  # the baseline is not compared with itself
    for name in ("finite_difference", "spline_velocity", "ablation"):
        row, per_seed = rows[name], rows[name]["difference_s"]
        assert set(per_seed) == {1000, 1001}
        base = [s["position"] for s in summaries]
        own = [s[name] for s in summaries]
        expected = [o["completion_mean_s"] - b["completion_mean_s"] for o, b in zip(own, base, strict=True)]
        assert list(per_seed.values()) == pytest.approx(expected)
        ses = [
            (o["completion_var_s2"] / o["successes"] + b["completion_var_s2"] / b["successes"]) ** 0.5
            for o, b in zip(own, base, strict=True)
        ]
        assert min(expected) <= row["pooled_difference_s"] <= max(expected)  # a weighted mean of the seeds'
        assert row["pooled_se_s"] < min(ses)  # two seeds know more than either
        tail = stats.norm.cdf if row["welch_alternative"] == "less" else stats.norm.sf
        assert row["p"] == pytest.approx(tail(row["pooled_difference_s"] / row["pooled_se_s"]))
    assert rows["finite_difference"]["p"] < 0.05  # faster with both seeds (p 0.027 and 0.0007 alone)


def test_only_studies_that_differ_in_their_training_seed_pool(documents):
    assert list(check_seed_studies(documents)) == [1000, 1001]
    other = copy.deepcopy(documents[1])
    other["settings"]["trials"] = 50
    with pytest.raises(ValueError, match=r"differ in \['trials'\]"):
        check_seed_studies([documents[0], other])
    with pytest.raises(ValueError, match="two studies of train_seed 1000"):
        check_seed_studies([documents[0], documents[0]])
    with pytest.raises(ValueError, match="two or more"):
        check_seed_studies(documents[:1])


def test_lerobot_ff_report_pools_several_studies_into_a_table_and_bands(tmp_path, capsys):
    assert cli_main(["report", *map(str, FILES), "--output-dir", str(tmp_path)]) == 0
    table = (tmp_path / POOLED_TABLE_FILE).read_text()
    assert "successes (seeds 1000 / 1001)" in table and "21/200 / 10/200" in table
    assert (tmp_path / BANDS_FILE).stat().st_size > 10_000
    assert table.strip() in capsys.readouterr().out
    sweep = tmp_path / "sweep.json"
    sweep.write_text(json.dumps({"experiment": "sweep", "episodes": []}))
    assert cli_main(["report", str(FILES[0]), str(sweep), "--output-dir", str(tmp_path)]) == 2
    assert "only studies pool" in capsys.readouterr().out
