"""Failure causes and placement offsets of a policy study's trials, per row.

A rollout records what the simulation's placement probe saw (:mod:`lerobot_ff.sim.placement`,
``MujocoDriver.trial_outcome``) with :func:`trial_fields`; :func:`summarise_failures` counts a
row's causes (they add up to its trials, or it raises) and describes its placement offsets;
:func:`failures_table` is the Markdown table beside Table II. Records written before the probe
existed have no ``cause``: their rows summarise to None and the table is left out.
"""

from __future__ import annotations

import numpy as np

from lerobot_ff.experiments.episode import label
from lerobot_ff.sim.placement import CAUSES

PLACEMENT_KEYS = (
    "cause",
    "cube_lifted",
    "placement_offset_m",
    "placement_offset_xy_m",
    "placement_tilt_rad",
    "placement_yaw_rad",
    "placement_time_s",
    "placement_within_capture",
)
CAUSE_LABELS = {
    "success": "success",
    "force_stop": "force stop",
    "never_grasped": "never grasped",
    "placed_off_axis": "placed off axis",
    "jammed": "jammed",
    "dropped_in_transfer": "dropped in transfer",
    "timeout": "timeout",
}


def trial_fields(outcome: dict) -> dict:
    """A trial record's fields (:data:`PLACEMENT_KEYS`, m, rad, s) from ``trial_outcome``'s dict;
    the placement's are None without an insertion attempt."""
    placement = outcome["placement"] or {}
    return {
        "cause": outcome["cause"],
        "cube_lifted": bool(outcome["cube_lifted"]),
        "placement_offset_m": placement.get("offset_m"),
        "placement_offset_xy_m": placement.get("offset_xy_m"),
        "placement_tilt_rad": placement.get("tilt_rad"),
        "placement_yaw_rad": placement.get("yaw_rad"),
        "placement_time_s": placement.get("time_s"),
        "placement_within_capture": placement.get("within_capture"),
    }


def summarise_failures(records: list[dict]) -> dict | None:
    """One row's ``causes`` ({cause: trials}, every cause of :data:`CAUSES`), ``attempts`` (trials
    with a placement), ``placement_offset_quartiles_m`` (25 / 50 / 75 %, None without attempts),
    ``within_capture`` (attempts) and ``placement_tilt_median_rad``; None when the records
    predate the probe. ValueError when some records have a cause and others not, a cause is
    unknown, or the successes disagree with the ``success`` cause."""
    with_cause = [r for r in records if r.get("cause") is not None]
    if not with_cause:
        return None
    if len(with_cause) != len(records):
        raise ValueError(f"{len(records) - len(with_cause)} of {len(records)} trials of a row have no cause")
    unknown = sorted({r["cause"] for r in records} - set(CAUSES))
    if unknown:
        raise ValueError(f"unknown failure causes {unknown}; known: {list(CAUSES)}")
    causes = {cause: sum(r["cause"] == cause for r in records) for cause in CAUSES}
    if causes["success"] != sum(bool(r["success"]) for r in records):
        raise ValueError("the trials' success flags disagree with their 'success' causes")
    offsets = [r["placement_offset_m"] for r in records if r.get("placement_offset_m") is not None]
    tilts = [r["placement_tilt_rad"] for r in records if r.get("placement_tilt_rad") is not None]
    return {
        "causes": causes,
        "attempts": len(offsets),
        "placement_offset_quartiles_m": [float(q) for q in np.percentile(offsets, [25, 50, 75])]
        if offsets
        else None,
        "within_capture": sum(bool(r.get("placement_within_capture")) for r in records),
        "placement_tilt_median_rad": float(np.median(tilts)) if tilts else None,
    }


def failures_table(summaries: list[dict]) -> str | None:
    """Markdown: per row the trials by cause (adding up to the row's trials), the insertion
    attempts, their offset's quartiles (mm), how many were within the chamfer's capture and the
    median tilt (mrad); None when no row has causes."""
    rows = [s for s in summaries if s.get("failures") is not None]
    if not rows:
        return None
    header = " | ".join(CAUSE_LABELS[cause] for cause in CAUSES)
    lines = [
        f"| row | trials | {header} | attempts | offset mm (25 / 50 / 75 %) | within capture | tilt mrad (median) |",
        "|---|" + "---|" * (len(CAUSES) + 5),
    ]
    for s in rows:
        f = s["failures"]
        if sum(f["causes"].values()) != s["episodes"]:
            raise ValueError(
                f"{s['controller']}: causes add up to {sum(f['causes'].values())}, not {s['episodes']}"
            )
        quartiles = f["placement_offset_quartiles_m"]
        offsets = "–" if quartiles is None else " / ".join(f"{q * 1e3:.1f}" for q in quartiles)
        tilt = f["placement_tilt_median_rad"]
        counts = " | ".join(str(f["causes"][cause]) for cause in CAUSES)
        lines.append(
            f"| {label(s['controller'])} | {s['episodes']} | {counts} | {f['attempts']} | {offsets} | "
            f"{f['within_capture']} | {'–' if tilt is None else f'{tilt * 1e3:.0f}'} |"
        )
    lines.append(
        "\nOne cause per trial (docs/EXPERIMENTS.md, *The placement probe and the failure causes*); "
        "offset and tilt of the cube at its first insertion attempt; capture: within 1.5 mm of the "
        "hole axis along x and y (half the clearance plus the chamfer)."
    )
    return "\n".join(lines)
