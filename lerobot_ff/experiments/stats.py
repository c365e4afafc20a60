"""Statistics of episode records: per-condition summaries and Welch's t-test against the baseline.

Works on the JSON records of :meth:`EpisodeResult.to_dict` (what a results file holds), so a
report can be recomputed from a saved file. Completion times are those of successful episodes
(as in the paper); the test is one-tailed: "this controller completes faster than the baseline",
or, for a record whose ``welch_alternative`` is ``"greater"`` (the policy study's ablation), "slower".
Controllers outside :data:`CONTROLLERS` (the policy study's rows) sort after them.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np
from scipy import stats

from lerobot_ff.experiments.episode import BASELINE, CONTROLLERS, label

CONDITION_KEYS = ("rate_hz", "stiffness_n_per_m", "mass_kg")  # what a comparison holds fixed
GROUP_KEYS = ("controller", *CONDITION_KEYS)


def group_key(record: dict) -> tuple:
    return tuple(record[key] for key in GROUP_KEYS)


def groups(records: Iterable[dict]) -> dict[tuple, list[dict]]:
    """Records by (controller, rate_hz, stiffness_n_per_m, mass_kg), conditions sorted, controllers
    in the order of :data:`CONTROLLERS`."""
    grouped: dict[tuple, list[dict]] = {}
    for record in records:
        grouped.setdefault(group_key(record), []).append(record)
    return dict(sorted(grouped.items(), key=lambda item: (item[0][1:], rank(item[0][0]))))


def rank(controller: str) -> int:
    """Position of a controller (or study row) in tables and plots: :data:`CONTROLLERS` order, others last."""
    order = list(CONTROLLERS)
    return order.index(controller) if controller in order else len(order)


def completion_times(records: Iterable[dict]) -> np.ndarray:
    """s: completion times of the successful episodes."""
    return np.array([r["completion_time_s"] for r in records if r["success"]], dtype=float)


def welch_test(sample: np.ndarray, baseline: np.ndarray, alternative: str) -> tuple[float, float]:
    """(t, p) of Welch's one-tailed t-test that ``sample``'s mean is below (``alternative="less"``)
    or above (``"greater"``) ``baseline``'s; NaN with fewer than two values on either side."""
    if alternative not in ("less", "greater"):
        raise ValueError(f"alternative must be 'less' or 'greater', got {alternative!r}")
    if len(sample) < 2 or len(baseline) < 2:
        return math.nan, math.nan
    result = stats.ttest_ind(sample, baseline, equal_var=False, alternative=alternative)
    return float(result.statistic), float(result.pvalue)


def _mean_std(values: np.ndarray) -> tuple[float | None, float | None]:
    values = values[np.isfinite(values)]
    if not len(values):
        return None, None
    return float(values.mean()), float(values.std(ddof=1)) if len(values) > 1 else 0.0


def summarise(records: Iterable[dict]) -> list[dict]:
    """One summary per (controller, condition): counts, success rate, completion time mean / std
    (s, sample std) and variance (s^2), transfer RMS error mean / std (m), insertion force peak
    mean / max (N), and Welch's t and one-tailed p against the baseline controller of the same
    condition (None for the baseline itself, or without a baseline), in the direction its records'
    ``welch_alternative`` names ("less" when they name none)."""
    grouped = groups(records)
    summaries = []
    for key, members in grouped.items():
        controller, condition = key[0], key[1:]
        times = completion_times(members)
        rms = np.array(
            [np.nan if r["transfer_rms_error_m"] is None else r["transfer_rms_error_m"] for r in members]
        )
        forces = np.array([r["insertion_force_peak_n"] for r in members], dtype=float)
        t_stat = p_value = None
        alternative = members[0].get("welch_alternative") or "less"
        baseline = grouped.get((BASELINE, *condition))
        if controller != BASELINE and baseline is not None:
            t, p = welch_test(times, completion_times(baseline), alternative)
            t_stat, p_value = (None, None) if math.isnan(t) else (t, p)
        completion_mean, completion_std = _mean_std(times)
        rms_mean, rms_std = _mean_std(rms)
        summaries.append(
            {
                **dict(zip(GROUP_KEYS, key, strict=True)),
                "episodes": len(members),
                "successes": len(times),
                "success_rate": len(times) / len(members),
                "completion_mean_s": completion_mean,
                "completion_std_s": completion_std,
                "completion_var_s2": None if completion_std is None else completion_std**2,
                "transfer_rms_mean_m": rms_mean,
                "transfer_rms_std_m": rms_std,
                "force_peak_mean_n": float(forces.mean()),
                "force_peak_max_n": float(forces.max()),
                "welch_t_vs_baseline": t_stat,
                "welch_p_vs_baseline": p_value,
                "welch_alternative": alternative,
            }
        )
    return summaries


def format_table(summaries: list[dict]) -> str:
    """The summaries as a fixed-width text table (times in s, errors in mm, forces in N)."""

    def fmt(value, spec: str) -> str:
        return "-" if value is None else format(value, spec)

    header = (
        f"{'rate Hz':>7} {'K N/m':>6} {'controller':<37} {'n':>3} {'success':>7} "
        f"{'completion s':>13} {'transfer RMS mm':>16} {'force peak N':>14} {'Welch t':>8} {'p (1-tail)':>10}"
    )
    lines = [header, "-" * len(header)]
    for s in summaries:
        completion = (
            "-"
            if s["completion_mean_s"] is None
            else f"{s['completion_mean_s']:.2f} ± {s['completion_std_s']:.2f}"
        )
        rms = (
            "-"
            if s["transfer_rms_mean_m"] is None
            else f"{s['transfer_rms_mean_m'] * 1e3:.2f} ± {s['transfer_rms_std_m'] * 1e3:.2f}"
        )
        force = f"{s['force_peak_mean_n']:.2f} / {s['force_peak_max_n']:.2f}"
        lines.append(
            f"{s['rate_hz']:>7g} {s['stiffness_n_per_m']:>6g} {label(s['controller']):<37} "
            f"{s['episodes']:>3} {s['success_rate']:>7.0%} {completion:>13} {rms:>16} {force:>14} "
            f"{fmt(s['welch_t_vs_baseline'], '.2f'):>8} {fmt(s['welch_p_vs_baseline'], '.2g'):>10}"
        )
    lines.append("completion: mean ± std of successful episodes; force peak: mean / max; Welch: vs baseline")
    return "\n".join(lines)


def markdown_table(summaries: list[dict]) -> str:
    """The summaries as the Markdown table of docs/EXPERIMENTS.md: success, completion time mean ± std
    (s) and its ratio to the baseline's at the same condition, transfer RMS (mm), insertion force
    peak mean / max (N), Welch's t and one-tailed p against the baseline."""

    def fmt(value, spec: str) -> str:
        return "–" if value is None else format(value, spec)

    baseline = {
        tuple(s[key] for key in CONDITION_KEYS): s["completion_mean_s"]
        for s in summaries
        if s["controller"] == BASELINE
    }
    lines = [
        "| rate Hz | K N/m | controller | success | completion s | vs baseline | transfer RMS mm "
        "| force peak N (mean / max) | Welch t, p |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for s in summaries:
        base = baseline.get(tuple(s[key] for key in CONDITION_KEYS))
        mean, std = s["completion_mean_s"], s["completion_std_s"]
        ratio = None if mean is None or not base else mean / base
        rms = s["transfer_rms_mean_m"]
        welch = (
            "–"
            if s["welch_t_vs_baseline"] is None
            else f"{s['welch_t_vs_baseline']:.2f}, {s['welch_p_vs_baseline']:.2g}"
        )
        lines.append(
            f"| {s['rate_hz']:g} | {s['stiffness_n_per_m']:g} | {label(s['controller'])} | {s['success_rate']:.0%} "
            f"| {'–' if mean is None else f'{mean:.2f} ± {std:.2f}'} | {fmt(ratio, '.2f')} "
            f"| {'–' if rms is None else f'{rms * 1e3:.2f} ± {s["transfer_rms_std_m"] * 1e3:.2f}'} "
            f"| {s['force_peak_mean_n']:.1f} / {s['force_peak_max_n']:.1f} | {welch} |"
        )
    return "\n".join(lines)
