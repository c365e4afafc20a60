"""The policy study over several training seeds: Table II's comparisons pooled with the seed as a
block, and the cumulative success with one band per row across the seeds.

Each seed's study trains its own policies on the same datasets and rolls them out on the same scene
seeds, so a seed shifts every row's times together as much as it shifts one row (the training's
luck). The pooled comparison therefore never mixes one seed's trials with another's: per seed, the
difference of a row's mean completion time from the baseline's, ``d = mean_row - mean_baseline``
(s), with Welch's variance ``v = var_row / N_row + var_baseline / N_baseline`` (s^2); over the
seeds the inverse-variance weighted mean ``d = sum(d_i / v_i) / sum(1 / v_i)`` with standard error
``sum(1 / v_i) ** -0.5`` (a fixed-effect, stratified estimate) and a one-tailed normal test in the
row's direction. The successes pool as counts.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy import stats

from lerobot_ff.experiments.episode import BASELINE, label
from lerobot_ff.experiments.policy_study.table import format_or_dash

POOLED_TABLE_FILE = "table_ii_pooled.md"
BANDS_FILE = "cumulative_success_seeds.png"


def check_seed_studies(documents: list[dict]) -> dict[int, dict]:
    """``{train_seed: document}`` of studies that differ in their training seed alone; else a
    ValueError saying what differs."""
    if len(documents) < 2:
        raise ValueError(f"pooling needs the studies of two or more training seeds, got {len(documents)}")
    by_seed: dict[int, dict] = {}
    first = {**documents[0]["settings"], "train_seed": None}
    for document in documents:
        settings = document["settings"]
        differing = sorted(
            k for k in set(first) | set(settings) if k != "train_seed" and first.get(k) != settings.get(k)
        )
        if differing:
            raise ValueError(f"the studies differ in {differing}, not in train_seed alone: they do not pool")
        if settings["train_seed"] in by_seed:
            raise ValueError(f"two studies of train_seed {settings['train_seed']}")
        by_seed[settings["train_seed"]] = document
    return dict(sorted(by_seed.items()))


def _difference(summary: dict, baseline: dict) -> tuple[float, float]:
    """A row's mean completion time minus the baseline's (s) and its Welch variance (s^2)."""
    variance = (
        summary["completion_var_s2"] / summary["successes"]
        + baseline["completion_var_s2"] / baseline["successes"]
    )
    return summary["completion_mean_s"] - baseline["completion_mean_s"], variance


def pooled_rows(documents: list[dict]) -> list[dict]:
    """Per row (in the studies' order): successes and trials per seed, the pooled success rate,
    each seed's mean difference from the baseline (s) and the pooled one with its standard error,
    z and one-tailed p (None for the baseline, or where a seed has fewer than two successes on
    either side)."""
    by_seed = check_seed_studies(documents)
    summaries = {seed: {s["controller"]: s for s in doc["summary"]} for seed, doc in by_seed.items()}
    rows = []
    for row in next(iter(summaries.values())):
        per_seed = {seed: summary[row] for seed, summary in summaries.items()}
        successes = {seed: s["successes"] for seed, s in per_seed.items()}
        trials = {seed: s["episodes"] for seed, s in per_seed.items()}
        alternative = next(iter(per_seed.values()))["welch_alternative"]
        entry = {
            "controller": row,
            "successes": successes,
            "trials": trials,
            "success_rate": sum(successes.values()) / sum(trials.values()),
            "welch_alternative": alternative,
            "difference_s": {},
            "pooled_difference_s": None,
            "pooled_se_s": None,
            "z": None,
            "p": None,
        }
        if row != BASELINE:
            compared = {  # seed -> (difference s, Welch variance s^2), where both sides have 2 successes
                seed: _difference(summary, summaries[seed][BASELINE])
                for seed, summary in per_seed.items()
                if min(summary["successes"], summaries[seed][BASELINE]["successes"]) >= 2
            }
            entry["difference_s"] = {seed: difference for seed, (difference, _) in compared.items()}
            if len(compared) == len(per_seed):
                differences, variances = np.array(list(compared.values())).T
                weights = 1.0 / variances
                pooled = float(np.dot(weights, differences) / weights.sum())
                se = float(weights.sum() ** -0.5)
                z = pooled / se
                p = stats.norm.cdf(z) if alternative == "less" else stats.norm.sf(z)
                entry.update(pooled_difference_s=pooled, pooled_se_s=se, z=z, p=float(p))
        rows.append(entry)
    return rows


def pooled_table(documents: list[dict]) -> str:
    """Markdown: per row the successes per training seed and pooled, each seed's mean completion
    time difference from the baseline and the pooled one (seed as a block) with z and one-tailed p."""
    rows = pooled_rows(documents)
    seeds = list(rows[0]["successes"])
    names = " / ".join(map(str, seeds))
    lines = [
        f"| row | successes (seeds {names}) | pooled success | difference from the baseline s (seeds {names}) "
        "| pooled difference s (± SE) | z | p (one-tailed) | p < 0.05 |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        counts = " / ".join(f"{row['successes'][s]}/{row['trials'][s]}" for s in seeds)
        differences = " / ".join(format_or_dash(row["difference_s"].get(s), "+.2f") for s in seeds)
        pooled = row["pooled_difference_s"]
        direction = "increase" if row["welch_alternative"] == "greater" else "decrease"
        significant = "–" if row["p"] is None else ("yes" if row["p"] < 0.05 else "no") + f" ({direction})"
        lines.append(
            f"| {label(row['controller'])} | {counts} | {row['success_rate']:.0%} | "
            f"{'–' if row['controller'] == BASELINE else differences} | "
            f"{'–' if pooled is None else f'{pooled:+.2f} ± {row["pooled_se_s"]:.2f}'} | {format_or_dash(row['z'], '.2f')} | "
            f"{format_or_dash(row['p'], '.3g')} | {significant} |"
        )
    lines.append(
        "\nThe seed as a block: each seed's difference of means with Welch's variance, pooled by inverse "
        "variance (fixed effect), a one-tailed normal test in the row's direction."
    )
    return "\n".join(lines)


def plot_seed_bands(documents: list[dict], path: str | Path) -> Path:
    """Cumulative success over time per row across the training seeds (mean, band from the lowest to
    the highest seed)."""
    from lerobot_ff.experiments.plots import plot_cumulative_success_bands

    by_seed = check_seed_studies(documents)
    horizon = float(next(iter(by_seed.values()))["settings"]["timeout_s"])
    episodes = {f"seed {seed}": document["episodes"] for seed, document in by_seed.items()}
    return plot_cumulative_success_bands(episodes, horizon, path)


def write_pooled_report(documents: list[dict], output_dir: Path) -> tuple[str, dict[str, Path]]:
    """The pooled table, and ``table_ii_pooled.md`` and ``cumulative_success_seeds.png`` of the
    studies written in ``output_dir``."""
    output_dir = Path(output_dir)
    output_dir.mkdir(parents=True, exist_ok=True)
    table = pooled_table(documents)
    path = output_dir / POOLED_TABLE_FILE
    path.write_text(table + "\n")
    return table, {"pooled_table": path, "seed_bands": plot_seed_bands(documents, output_dir / BANDS_FILE)}
