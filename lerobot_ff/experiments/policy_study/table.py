"""The policy study's Table II beside the paper's, its summary (with the seam jumps) and its report
files: what ``lerobot-ff report`` needs of the study, and nothing of its stages."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lerobot_ff.experiments.episode import label
from lerobot_ff.experiments.failures import failures_table, summarise_failures
from lerobot_ff.experiments.policy_study.config import EXPERIMENT

TABLE_FILE = "table_ii.md"

PAPER_TABLE_II = {  # pi0.5 on the real cell, 20 s cutoff: mean s, variance s^2, N, t, one-tailed p
    "position": (7.35, 1.99, 71, None, None),
    "finite_difference": (6.05, 1.71, 70, -5.70, "< 0.001"),
    "spline_velocity": (7.45, 4.75, 94, 0.32, "0.626"),
    "ablation": (10.01, 6.10, 49, 7.47, "< 0.001"),
}
PAPER_SPLINE_SUCCESS_BY_20_S = 0.792
STUDY_EPISODE_KEYS = (
    "controller",
    "rate_hz",
    "stiffness_n_per_m",
    "mass_kg",
    "seed",
    "success",
    "completion_time_s",
    "transfer_rms_error_m",
    "insertion_force_peak_n",
    "seam_velocity_jump_mean_mps",
)


def format_or_dash(value, spec: str) -> str:
    """``value`` formatted with ``spec``, or a dash where it is None or NaN (not measured)."""
    return "–" if value is None or value != value else format(value, spec)


def table_ii(summaries: list[dict]) -> str:
    """Markdown: the paper's Table II columns (completion time mean and variance of successful
    trials, N, Welch t, one-tailed p, significance at 0.05) for ours beside the paper's, plus
    success rate, insertion force peak and transfer RMS."""
    lines = [
        "| row | mean s | variance s² | N | t | p (one-tailed) | p < 0.05 | success | force peak N "
        "(mean / max) | transfer RMS mm | seam jump mm/s | paper: mean, var, N, t, p |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for s in summaries:
        p = s["welch_p_vs_baseline"]
        direction = "increase" if s.get("welch_alternative") == "greater" else "decrease"
        significant = "–" if p is None else ("yes" if p < 0.05 else "no") + f" ({direction})"
        paper = PAPER_TABLE_II.get(s["controller"])
        paper_text = (
            "–"
            if paper is None
            else f"{paper[0]:.2f}, {paper[1]:.2f}, {paper[2]}, {format_or_dash(paper[3], '.2f')}, {paper[4] or '–'}"
        )
        seam = s.get("seam_jump_mean_mps")
        rms = s["transfer_rms_mean_m"]
        lines.append(
            f"| {label(s['controller'])} | {format_or_dash(s['completion_mean_s'], '.2f')} | "
            f"{format_or_dash(s['completion_var_s2'], '.2f')} | {s['successes']} | {format_or_dash(s['welch_t_vs_baseline'], '.2f')} | "
            f"{format_or_dash(p, '.3g')} | {significant} | {s['success_rate']:.0%} ({s['successes']}/{s['episodes']}) | "
            f"{s['force_peak_mean_n']:.1f} / {s['force_peak_max_n']:.1f} | "
            f"{'–' if rms is None else f'{rms * 1e3:.1f}'} | {'–' if seam is None else f'{seam * 1e3:.1f}'} | "
            f"{paper_text} |"
        )
    lines.append(
        f"\nN: successful trials (completion times are theirs). Paper: π0.5 on the real cell; its spline "
        f"policy reached {PAPER_SPLINE_SUCCESS_BY_20_S:.1%} success by 20 s."
    )
    failures = failures_table(summaries)
    if failures is not None:
        lines.append(f"\n{failures}")
    return "\n".join(lines)


def summarise_study(records: list[dict]) -> list[dict]:
    """:func:`~lerobot_ff.experiments.stats.summarise` plus the mean seam jump per row (m/s) and
    its failure causes and placements (``failures``: :func:`~lerobot_ff.experiments.failures.summarise_failures`)."""
    from lerobot_ff.experiments.stats import group_key, summarise

    summaries = summarise(records)
    for summary in summaries:
        key = tuple(summary[k] for k in ("controller", "rate_hz", "stiffness_n_per_m", "mass_kg"))
        jumps = [r["seam_velocity_jump_mean_mps"] for r in records if group_key(r) == key]
        jumps = [j for j in jumps if j is not None]
        summary["seam_jump_mean_mps"] = float(np.mean(jumps)) if jumps else None
        summary["failures"] = summarise_failures([r for r in records if group_key(r) == key])
    return summaries


def is_study(document: dict) -> bool:
    return str(document.get("experiment", "")).startswith(EXPERIMENT)


def write_report(document: dict, output_dir: Path, plots: bool = True) -> dict[str, Path]:
    """``table_ii.md`` and (``plots``) the plots (cumulative success, completion times, seam
    jumps, success by placement) of a study's results document into ``output_dir``; the files by name."""
    from lerobot_ff.experiments.plots import plot_all

    output_dir = Path(output_dir)
    output_dir.mkdir(parents=True, exist_ok=True)
    table = output_dir / TABLE_FILE
    table.write_text(table_ii(document["summary"]) + "\n")
    files = {"table": table}
    if plots:
        files.update({path.stem: path for path in plot_all(document, output_dir)})
    return files
