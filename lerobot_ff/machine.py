"""What a results file says about the machine it ran on: the benchmarks' JSON and the experiments'
results files both carry it (timings only compare within one machine)."""

from __future__ import annotations

import os
import platform

import numpy as np
import scipy


def machine_info() -> dict:
    """CPU, load and library versions of this run."""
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
