"""What every benchmark's JSON carries: machine facts, and the file itself."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from lerobot_ff.machine import machine_info

__all__ = [
    "machine_info",
    "write_report",
]  # machine_info lives in lerobot_ff.machine (experiments use it too)


def _json_default(value):
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def write_report(report: dict, output: str | Path) -> Path:
    """Write ``report`` as indented JSON to ``output`` (parents created; numpy scalars allowed)."""
    path = Path(output)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(report, indent=2, default=_json_default) + "\n")
    print(f"wrote {path}")
    return path
