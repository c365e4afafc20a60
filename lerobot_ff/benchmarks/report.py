"""What every benchmark's JSON carries: machine facts, and the file itself."""

from __future__ import annotations

import json
import os
import platform
from pathlib import Path

import numpy as np
import scipy


def machine_info() -> dict:
    """CPU, load and library versions of this run (timings only compare within one machine)."""
    return {
        "cpu_count": os.cpu_count(),
        "cpus_usable": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None,
        "load_average_1min_end": os.getloadavg()[0] if hasattr(os, "getloadavg") else None,
        "machine": platform.machine(),
        "processor": platform.processor(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "OPENBLAS_CORETYPE": os.environ.get("OPENBLAS_CORETYPE"),
    }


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


def write_benchmark(
    name: str, quick: bool, settings: dict, rows: list, metrics: dict, output: str | Path
) -> Path:
    """:func:`write_report` of benchmark ``name``'s layout: its settings, rows, metrics and this machine."""
    report = {"benchmark": name, "quick": quick, "settings": settings, "rows": rows, "metrics": metrics}
    return write_report({**report, "machine": machine_info()}, output)
