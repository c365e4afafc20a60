"""Policy-study test helpers: trial records as the study's rollouts write them."""

from __future__ import annotations

from lerobot_ff.experiments.policy_study import ROWS


def study_records(times: dict[str, list[float | None]]) -> list[dict]:
    """Trial records of the rows in ``times`` (None: a failed trial), as rollouts write them."""
    records = []
    for row, values in times.items():
        for seed, value in enumerate(values):
            records.append(
                {
                    "index": len(records),
                    "controller": row,
                    "welch_alternative": ROWS[row].welch_alternative,
                    "rate_hz": 15.0,
                    "stiffness_n_per_m": 500.0,
                    "mass_kg": 5.0,
                    "seed": seed,
                    "timeout_s": 20.0,
                    "success": value is not None,
                    "completion_time_s": value,
                    "transfer_rms_error_m": 0.002,
                    "insertion_force_peak_n": 10.0 + seed,
                    "seam_velocity_jump_mean_mps": 0.05 if row != "spline_velocity" else 0.001,
                    "interior_velocity_jump_mean_mps": 0.01,
                    "sim_time_s": value or 20.0,
                }
            )
    return records
