"""notebooks/analysis.ipynb runs, headless (nbclient), on the committed example results and a small
recorded dataset, and is committed without outputs."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

NOTEBOOK = Path(__file__).resolve().parents[1] / "notebooks" / "analysis.ipynb"


def execute(parameters: dict[str, object], cwd: Path):
    """The notebook run with its ``parameters`` cell replaced by ``parameters`` (as Python literals,
    Path values as ``Path(...)``), in ``cwd``; returns the executed notebook."""
    import nbformat
    from nbclient import NotebookClient

    notebook = nbformat.read(NOTEBOOK, as_version=4)
    (cell,) = [c for c in notebook.cells if "parameters" in c.metadata.get("tags", [])]
    lines = ["from pathlib import Path"]
    lines += [
        f"{name} = {f'Path({str(value)!r})' if isinstance(value, Path) else repr(value)}"
        for name, value in parameters.items()
    ]
    cell.source = "\n".join(lines)
    NotebookClient(
        notebook, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(cwd)}}
    ).execute()
    return notebook


def text_of(notebook) -> str:
    """Everything the cells printed or displayed as text or Markdown."""
    parts = []
    for cell in notebook.cells:
        for output in cell.get("outputs", []):
            parts.append(output.get("text", ""))
            data = output.get("data", {})
            parts += [data.get("text/markdown", ""), data.get("text/plain", "")]
    return "\n".join(parts)


def test_the_notebook_is_committed_without_outputs():
    notebook = json.loads(NOTEBOOK.read_text())
    for cell in notebook["cells"]:
        if cell["cell_type"] == "code":
            assert cell["outputs"] == [] and cell["execution_count"] is None, (
                "clear the outputs before committing"
            )
    assert sum("parameters" in c["metadata"].get("tags", []) for c in notebook["cells"]) == 1


@pytest.mark.slow
def test_the_notebook_runs_on_the_example_results_and_a_recorded_dataset(sim_dataset, tmp_path):
    figures = tmp_path / "figures"
    notebook = execute(
        {"RESULTS": NOTEBOOK.parent / "example" / "results.json", "DATASET": sim_dataset.bspline_root,
         "EPISODE": 1, "FIGURES": figures},
        cwd=NOTEBOOK.parent,
    )  # fmt: skip
    text = text_of(notebook)
    assert "example: 16 episodes from 1 file(s)" in text
    assert "| 15 | 500 | position only (baseline) | 100% |" in text  # the Markdown table
    assert "No seam jumps in these results" in text
    for name in (
        "cumulative_success.png",
        "completion_times.png",
        "tracking_traces_15hz_k500_m5.png",
        "episode.png",
    ):
        assert (figures / name).read_bytes()[:4] == b"\x89PNG", name
    assert count_images(notebook) == 4


def count_images(notebook) -> int:
    return sum("image/png" in o.get("data", {}) for c in notebook.cells for o in c.get("outputs", []))


@pytest.mark.slow
def test_the_notebook_merges_shards_plots_seam_jumps_and_goes_on_without_a_dataset(tmp_path):
    """A multirun directory of two shards whose episodes carry seam jumps (as the policy study's do)."""
    from lerobot_ff.experiments.results import read_results, write_results

    example = read_results(NOTEBOOK.parent / "example" / "results.json")
    total = len(example["episodes"])
    for number, part in enumerate((example["episodes"][::2], example["episodes"][1::2])):
        episodes = [
            {
                **e,
                "seam_velocity_jump_mean_mps": 0.01 * (1 + e["seed"]),
                "interior_velocity_jump_mean_mps": 0.001,
            }
            for e in part
        ]
        shard = {
            **example,
            "episodes": episodes,
            "traces": [],
            "shard": {"selection": {"n": number}, "episodes_total": total},
        }
        write_results(shard, tmp_path / "multirun" / str(number) / "results.json")
    notebook = execute(
        {"RESULTS": tmp_path / "multirun", "DATASET": None, "EPISODE": 0, "FIGURES": tmp_path / "figures"},
        cwd=tmp_path,  # no ../outputs/demo here: no dataset to find
    )
    text = text_of(notebook)
    assert f"example: {total} episodes from 2 file(s)" in text
    assert "These results hold no traces" in text and "No dataset: set DATASET" in text
    assert (tmp_path / "figures" / "seam_jumps.png").read_bytes()[:4] == b"\x89PNG"
    assert count_images(notebook) == 3  # cumulative success, completion times, seam jumps
