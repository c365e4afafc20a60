"""PNG plots of a results document (matplotlib, no display needed).

- ``completion_times.png``: completion-time distributions per controller, one panel per condition
  (rate, stiffness);
- ``cumulative_success.png``: the fraction of all episodes that have succeeded by time t (the
  paper's "cumulative success rate over task execution time"), one panel per condition;
- ``tracking_traces.png`` (``tracking_traces_<rate>hz_k<K>_m<M>.png`` for several conditions): reference
  vs measured TCP position and the tracking error over one episode per controller, the transfer
  phase shaded;
- ``seam_jumps.png``, when the episodes have them (policy rollouts; teleoperation has no action
  chunks): the reference velocity jump at chunk seams beside the one at other frames;
- ``success_by_placement.png``, when the episodes have a placement probe (policy rollouts): the
  success rate against the cube's offset from the hole axis at its first insertion attempt, per row.

:func:`plot_episode` draws one recorded episode (``lerobot_ff.view.load_episode``): its 500 Hz
reference and measured pose, its frame-rate actions and, for a converted dataset, the spline.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lerobot_ff.contracts import POSE_KEYS
from lerobot_ff.experiments.episode import label as _label
from lerobot_ff.experiments.stats import CONDITION_KEYS
from lerobot_ff.experiments.stats import rank as _rank

COLOURS = {
    "position": "tab:gray",
    "finite_difference": "tab:blue",
    "spline_velocity": "tab:orange",
    "spline_acceleration": "tab:green",
    "ablation": "tab:red",
}
PANEL_WIDTH_IN = 4.2
MIN_FIGURE_WIDTH_IN = 6.4  # one panel: room for the title and a two-column legend
LINESTYLES = {  # curves that coincide (the two spline modes often do) stay distinguishable
    "position": "-",
    "finite_difference": "-",
    "spline_velocity": "--",
    "spline_acceleration": ":",
}


def _pyplot():
    # Here, not at the top: matplotlib.pyplot costs 4.9 s of import (measured with -X importtime
    # after `import lerobot_ff`), and `lerobot-ff` imports this module for every command.
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _colour(name: str) -> str:
    return COLOURS.get(name, "tab:purple")


def _condition(record: dict) -> tuple:
    return tuple(record[key] for key in CONDITION_KEYS)


def _title(condition: tuple) -> str:
    rate, stiffness, mass = condition
    return f"{rate:g} Hz, K = {stiffness:g} N/m, M = {mass:g} kg"


def _panels(
    plt, count: int, width: float = 4.2, height: float = 3.4, sharey: bool = False, extra: float = 0.0
):
    """A grid of ``count`` panels (at most 4 a row), ``extra`` inches added below them."""
    columns = min(count, 4)
    rows = -(-count // columns)
    figure_width = max(width * columns, MIN_FIGURE_WIDTH_IN)
    fig, axes = plt.subplots(
        rows, columns, figsize=(figure_width, height * rows + extra), squeeze=False, sharey=sharey
    )
    for ax in axes.flat[count:]:
        ax.set_visible(False)
    return fig, list(axes.flat)


def _by_condition(records: list[dict]) -> dict[tuple, dict[str, list[dict]]]:
    out: dict[tuple, dict[str, list[dict]]] = {}
    for record in records:
        out.setdefault(_condition(record), {}).setdefault(record["controller"], []).append(record)
    return {
        condition: dict(sorted(by.items(), key=lambda item: _rank(item[0])))
        for condition, by in sorted(out.items())
    }


def plot_completion_times(records: list[dict], path: str | Path) -> Path:
    """Box plot and points of the successful episodes' completion times (s) per controller, on one
    time axis for every condition; under each controller, how many of its episodes succeeded."""
    plt = _pyplot()
    conditions = _by_condition(records)
    fig, axes = _panels(plt, len(conditions), sharey=True)
    rng = np.random.default_rng(0)  # jitter of the points only
    for ax, (condition, by_controller) in zip(axes, conditions.items(), strict=False):
        names = list(by_controller)
        times = [[r["completion_time_s"] for r in by_controller[n] if r["success"]] for n in names]
        ax.boxplot(
            [t if t else [np.nan] for t in times],
            widths=0.5,
            showfliers=False,
            medianprops={"color": "black", "linewidth": 1.5},
        )
        for i, (name, values) in enumerate(zip(names, times, strict=True), start=1):
            ax.scatter(
                i + rng.uniform(-0.15, 0.15, len(values)),
                values,
                s=12,
                color=_colour(name),
                alpha=0.8,
                zorder=3,
            )
        labels = [
            f"{n.replace('_', chr(10))}\n{len(t)}/{len(by_controller[n])} ok"
            for n, t in zip(names, times, strict=True)
        ]
        ax.set_xticks(range(1, len(names) + 1), labels, fontsize=8)
        ax.set_title(_title(condition), fontsize=9)
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel("completion time (s)")
    fig.suptitle("Completion time of successful episodes")
    return _save(plt, fig, path)


def plot_cumulative_success(records: list[dict], path: str | Path) -> Path:
    """Fraction of all episodes (failures included) succeeded by time t (s), per controller; the
    legend sits below the panels, where it covers no curve."""
    plt = _pyplot()
    conditions = _by_condition(records)
    order = sorted({name for by in conditions.values() for name in by}, key=_rank)
    width = max(PANEL_WIDTH_IN * min(len(conditions), 4), MIN_FIGURE_WIDTH_IN)
    legend_columns = min(len(order), 4 if width >= 8.0 else 2)  # in one row, or two
    legend_height = 0.25 + 0.2 * -(-len(order) // legend_columns)  # in
    fig, axes = _panels(plt, len(conditions), sharey=True, extra=legend_height)
    shown: dict[str, object] = {}
    for ax, (condition, by_controller) in zip(axes, conditions.items(), strict=False):
        horizon = max(
            float(r.get("timeout_s") or r["completion_time_s"] or 0.0)
            for r in sum(by_controller.values(), [])
        )
        for name, members in by_controller.items():
            times = np.sort([r["completion_time_s"] for r in members if r["success"]])
            steps = np.arange(1, len(times) + 1) / len(members)
            (line,) = ax.step(
                np.concatenate([[0.0], times, [horizon]]),
                np.concatenate([[0.0], steps, [steps[-1] if len(steps) else 0.0]]),
                where="post",
                color=_colour(name),
                linestyle=LINESTYLES.get(name, "-"),
                linewidth=1.8,
            )
            shown.setdefault(name, line)
        ax.set_xlim(0.0, horizon)
        ax.xaxis.set_major_locator(plt.MaxNLocator(5))  # labels of neighbouring panels stay apart
        ax.set_ylim(0.0, 1.02)
        ax.set_xlabel("time (s)")
        ax.set_title(_title(condition), fontsize=9)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("fraction of all episodes succeeded")
    fig.legend(
        [shown[name] for name in order],
        [_label(name) for name in order],
        loc="lower center",
        ncol=legend_columns,
        fontsize=8,
        frameon=False,
    )
    fig.suptitle("Cumulative success over time")
    return _save(plt, fig, path, bottom=legend_height / fig.get_figheight())


def plot_cumulative_success_bands(runs: dict[str, list[dict]], horizon_s: float, path: str | Path) -> Path:
    """Cumulative success over time per controller across several runs of the same trials (``runs``:
    name -> its episodes, e.g. one per training seed): the mean over the runs and a band from the
    lowest to the highest, up to ``horizon_s`` (s)."""
    plt = _pyplot()
    grid = np.linspace(0.0, horizon_s, 401)
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    controllers = sorted({r["controller"] for records in runs.values() for r in records}, key=_rank)
    for name in controllers:
        curves = []
        for records in runs.values():
            members = [r for r in records if r["controller"] == name]
            times = np.sort([r["completion_time_s"] for r in members if r["success"]])
            curves.append(np.searchsorted(times, grid, side="right") / len(members))
        curves = np.array(curves)
        ax.fill_between(
            grid, curves.min(axis=0), curves.max(axis=0), color=_colour(name), alpha=0.2, linewidth=0
        )
        ax.plot(
            grid,
            curves.mean(axis=0),
            color=_colour(name),
            linestyle=LINESTYLES.get(name, "-"),
            label=_label(name),
        )
    ax.set_xlim(0.0, horizon_s)
    ax.set_ylim(0.0, 1.02)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("fraction of all episodes succeeded")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, frameon=False, loc="upper left")
    ax.set_title(f"Cumulative success over {', '.join(runs)} (mean; band: lowest to highest)", fontsize=9)
    return _save(plt, fig, path)


def plot_tracking_traces(
    traces: list[dict], path: str | Path, condition: tuple | None = None, episodes: list[dict] | None = None
) -> Path:
    """Per controller (one trace each, of ``condition``, default the first trace's): the reference
    and measured TCP coordinate that moves most during the transfer, and |x_d - x| (mm). With the
    ``episodes`` records (matched by ``index``) each row says how its episode ended and its
    transfer RMS error."""
    if not traces:
        raise ValueError("no traces to plot: run at least one episode with keep_telemetry=True")
    condition = condition or _condition(traces[0])
    chosen = {}
    for tr in traces:
        if _condition(tr) == condition:
            chosen.setdefault(tr["controller"], tr)
    if not chosen:
        raise ValueError(f"no trace of condition {condition} (rate_hz, stiffness_n_per_m, mass_kg)")
    by_index = {record.get("index"): record for record in episodes or []}
    plt = _pyplot()
    fig, axes = plt.subplots(len(chosen), 2, figsize=(11, 2.4 * len(chosen)), squeeze=False, sharex=True)
    for row, name in enumerate(sorted(chosen, key=_rank)):
        tr = chosen[name]
        t, x_d, x = np.asarray(tr["t"]), np.asarray(tr["x_d"]), np.asarray(tr["x"])
        axis = _moving_axis(t, x_d, tr["transfer"])
        left, right = axes[row]
        left.plot(t, x_d[:, axis], color="k", lw=1.0, label="reference x_d")
        left.plot(t, x[:, axis], color=_colour(name), lw=1.4, label="measured x")
        right.plot(t, np.linalg.norm(x_d - x, axis=1) * 1e3, color=_colour(name), lw=1.0)
        for ax in (left, right):
            for start, end in tr["transfer"]:
                ax.axvspan(start, end, color="gold", alpha=0.25, lw=0)
            ax.grid(alpha=0.3)
        left.set_ylabel(f"{'xyz'[axis]} (m)")
        left.set_title(f"{_label(name)} (seed {tr['seed']})", fontsize=9, loc="left")
        right.set_ylabel("|x_d - x| (mm)")
        if (record := by_index.get(tr.get("index"))) is not None:
            right.set_title(_outcome(record), fontsize=9, loc="left")
    axes[0][0].legend(fontsize=7, loc="best")
    for ax in axes[-1]:
        ax.set_xlabel("time (s); transfer phase shaded")
    fig.suptitle(f"Tracking, {_title(condition)}")
    return _save(plt, fig, path)


def _outcome(record: dict) -> str:
    ended = (
        f"done in {record['completion_time_s']:.2f} s"
        if record["success"]
        else f"FAILED (no success in {record.get('timeout_s', record['sim_time_s']):g} s)"
    )
    rms = record["transfer_rms_error_m"]
    return ended + ("" if rms is None else f"; transfer RMS {rms * 1e3:.2f} mm")


SEAM_KEYS = ("seam_velocity_jump_mean_mps", "interior_velocity_jump_mean_mps")
"""Per-episode reference velocity jumps (m/s) at the frames that start an action chunk and at the
others (the policy study's rollouts record them)."""


def has_seam_jumps(records: list[dict]) -> bool:
    return any(record.get(SEAM_KEYS[0]) is not None for record in records)


def plot_seam_jumps(records: list[dict], path: str | Path) -> Path:
    """Per controller and condition: box plots of the episodes' mean reference velocity jump at
    chunk seams (filled) and at the other frames (hollow), m/s. ValueError without seam jumps."""
    if not has_seam_jumps(records):
        raise ValueError(f"no episode has {SEAM_KEYS[0]}: seam jumps come from policy rollouts")
    plt = _pyplot()
    conditions = _by_condition([r for r in records if r.get(SEAM_KEYS[0]) is not None])
    fig, axes = _panels(plt, len(conditions), sharey=True)
    for ax, (condition, by_controller) in zip(axes, conditions.items(), strict=False):
        names = list(by_controller)
        for offset, key, filled in ((-0.18, SEAM_KEYS[0], True), (0.18, SEAM_KEYS[1], False)):
            values = [[r[key] for r in by_controller[n] if r.get(key) is not None] or [np.nan] for n in names]
            parts = ax.boxplot(
                values,
                positions=np.arange(1, len(names) + 1) + offset,
                widths=0.3,
                showfliers=False,
                patch_artist=True,
                medianprops={"color": "black"},
            )
            for box, name in zip(parts["boxes"], names, strict=True):
                box.set_facecolor(_colour(name) if filled else "white")
                box.set_edgecolor(_colour(name))
        ax.set_xticks(range(1, len(names) + 1), [n.replace("_", "\n") for n in names], fontsize=8)
        ax.set_title(_title(condition), fontsize=9)
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel("reference velocity jump (m/s)")
    fig.suptitle("Velocity jumps at chunk seams (filled) and at other frames (hollow)")
    return _save(plt, fig, path)


def plot_episode(episode, path: str | Path) -> Path:
    """One recorded episode (``lerobot_ff.view.EpisodeData``): per TCP coordinate, the 500 Hz
    reference and measured pose, the frame-rate actions (dots) and, converted, the spline the
    control points make (dashed) beside the source actions the spline was fitted to (crosses)."""
    frames, log = episode.frames, episode.telemetry
    names = frames.names.get("action", [])
    plt = _pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(10, 6.6), sharex=True)
    for axis, (ax, key) in enumerate(zip(axes, POSE_KEYS[:3], strict=True)):
        if log is not None:
            ax.plot(log["t"], log["x_d"][:, axis], color="k", lw=1.0, label="reference x_d (500 Hz)")
            ax.plot(log["t"], log["x"][:, axis], color="tab:blue", lw=1.2, label="measured x (500 Hz)")
        if key in names:
            label = "control points (frames)" if episode.converted else "actions (frames)"
            ax.plot(
                frames.timestamps,
                frames.vectors["action"][:, names.index(key)],
                ".",
                ms=4,
                color="tab:red",
                label=label,
            )
        if episode.spline is not None:
            ax.plot(
                episode.spline_t,
                episode.spline[:, axis],
                "--",
                color="tab:orange",
                lw=1.4,
                label="spline of the control points",
            )
        if episode.source_actions is not None:
            source = episode.source_actions[:, names.index(key)]
            ax.plot(frames.timestamps, source, "x", ms=4, color="tab:green", label="source actions (fitted)")
        ax.set_ylabel(f"{key[0]} (m)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="best", ncol=2)
    axes[-1].set_xlabel("time (s) since the episode's first frame")
    kind = "converted (spline action space)" if episode.converted else "recorded"
    fig.suptitle(f"Episode {episode.episode} of {episode.root.name}, {kind}")
    return _save(plt, fig, path)


def _moving_axis(t: np.ndarray, x_d: np.ndarray, transfer: list) -> int:
    """The coordinate (0..2) the reference moves most in during the transfer (whole episode if none)."""
    inside = np.zeros(len(t), dtype=bool)
    for start, end in transfer:
        inside |= (t >= start) & (t < end)
    window = x_d[inside] if inside.any() else x_d
    return int(np.argmax(np.ptp(window, axis=0)))


CAPTURE_MM = (
    1.5  # the study's fixture: half the clearance plus the chamfer (lerobot_ff.sim.placement.capture_m)
)
PLACEMENT_BINS_MM = (0.0, 0.5, 1.0, CAPTURE_MM, 2.0, 3.0, 5.0, 10.0, np.inf)
"""Edges (mm) of the offset bins of :func:`plot_success_by_placement`: the clearance (0.5 mm a side)
and the chamfer's capture are edges."""


def has_placements(records: list[dict]) -> bool:
    return any(record.get("placement_offset_m") is not None for record in records)


def plot_success_by_placement(records: list[dict], path: str | Path) -> Path:
    """Per row: the fraction of the trials whose first insertion attempt was within each offset bin
    (:data:`PLACEMENT_BINS_MM`, the cube centre's distance from the hole axis) that succeeded, the
    number of those trials beside each point; trials without an attempt are left out (the failure
    table counts them). ValueError without placements."""
    if not has_placements(records):
        raise ValueError("no episode has placement_offset_m: placements come from the probe's rollouts")
    plt = _pyplot()
    placed = [r for r in records if r.get("placement_offset_m") is not None]
    by_row: dict[str, list[dict]] = {}
    for record in placed:
        by_row.setdefault(record["controller"], []).append(record)
    edges = np.array(PLACEMENT_BINS_MM)
    names = [
        f"{low:g}–{high:g}" if np.isfinite(high) else f"> {low:g}"
        for low, high in zip(edges[:-1], edges[1:], strict=True)
    ]
    fig, ax = plt.subplots(figsize=(MIN_FIGURE_WIDTH_IN + 1.6, 4.2))
    rows = sorted(by_row, key=_rank)
    for shift, name in zip(np.linspace(-0.2, 0.2, len(rows)), rows, strict=True):
        offsets_mm = np.array([r["placement_offset_m"] for r in by_row[name]]) * 1e3
        success = np.array([bool(r["success"]) for r in by_row[name]])
        bins = np.digitize(offsets_mm, edges[1:-1])
        counts = np.bincount(bins, minlength=len(names))
        rates = np.bincount(bins, weights=success, minlength=len(names)) / np.maximum(counts, 1)
        shown = counts > 0
        x = np.arange(len(names))[shown] + shift
        ax.plot(
            x,
            rates[shown],
            "o",
            color=_colour(name),
            linestyle=LINESTYLES.get(name, "-"),
            label=_label(name),
        )
        for xi, rate, count in zip(x, rates[shown], counts[shown], strict=True):
            ax.annotate(
                str(count), (xi, rate), textcoords="offset points", xytext=(0, 5), fontsize=6, ha="center"
            )
    capture = PLACEMENT_BINS_MM.index(CAPTURE_MM) - 0.5  # between the bins either side of the edge
    ax.axvline(capture, color="black", linewidth=0.8, linestyle="--")
    ax.text(capture + 0.05, 1.05, f"chamfer's capture, {CAPTURE_MM:g} mm", fontsize=7)
    ax.set_xticks(range(len(names)), names, fontsize=8)
    ax.set_xlabel("offset of the cube from the hole axis at its first insertion attempt (mm)")
    ax.set_ylabel("fraction of those trials succeeded")
    ax.set_ylim(-0.02, 1.1)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper right", frameon=False)
    ax.set_title("Success against placement (number of trials beside each point)", fontsize=10)
    return _save(plt, fig, path)


def _save(plt, fig, path: str | Path, bottom: float = 0.0) -> Path:
    """Write ``fig`` as a PNG at ``DPI``; ``bottom``: fraction of the height kept free (a legend)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout(rect=(0.0, bottom, 1.0, 1.0))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_all(document: dict, output_dir: str | Path) -> list[Path]:
    """Every plot of a results document into ``output_dir``; returns the files written."""
    output_dir = Path(output_dir)
    paths = [
        plot_completion_times(document["episodes"], output_dir / "completion_times.png"),
        plot_cumulative_success(document["episodes"], output_dir / "cumulative_success.png"),
    ]
    conditions = sorted({_condition(tr) for tr in document.get("traces", [])})
    for condition in conditions:
        rate, stiffness, mass = condition
        name = (
            "tracking_traces"
            if len(conditions) == 1
            else f"tracking_traces_{rate:g}hz_k{stiffness:g}_m{mass:g}"
        )
        paths.append(
            plot_tracking_traces(
                document["traces"], output_dir / f"{name}.png", condition, document["episodes"]
            )
        )
    if has_seam_jumps(document["episodes"]):
        paths.append(plot_seam_jumps(document["episodes"], output_dir / "seam_jumps.png"))
    if has_placements(document["episodes"]):
        paths.append(plot_success_by_placement(document["episodes"], output_dir / "success_by_placement.png"))
    return paths
