"""A floor under the standard deviation of named entries of a dataset's ``meta/stats.json``.

LeRobot normalises ``MEAN_STD`` features as ``(x - mean) / (std + 1e-8)``. An entry that is constant
in every demonstration frame (a wrench component that never leaves ``ur_ff``'s dead band, the
reference's rotation with the tool held pointing down) has ``std = 0``, and any non-zero value at
rollout then becomes an input of the order of 1e8. :func:`floor_std` raises such a standard
deviation to a floor in the entry's units (its resolution: the dead band, a fraction of a degree),
so that a deviation the demonstrations never showed stays a bounded input. Only ``stats.json``
changes (what ``lerobot-train`` normalises with); the frames and the per-episode statistics stay.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path

from lerobot_ff.contracts import REFERENCE_KEYS, WRENCH_KEYS
from lerobot_ff.datasets.source import INFO_PATH, STATS_PATH

WRENCH_STD_FLOOR = {key: (2.0 if key.endswith(".N") else 0.2) for key in WRENCH_KEYS}
"""N and N m: ``ur_ff``'s default wrench dead band (a component below it reads exactly 0)."""
REFERENCE_STD_FLOOR = {key: (1e-3 if key[0] in "xyz" else 1e-2) for key in REFERENCE_KEYS}
"""m and rad (about 0.6 degree) for the reference pose's entries."""


def floor_std(root: str | Path, feature: str, floors: Mapping[str, float]) -> dict[str, tuple[float, float]]:
    """Raise ``std`` of ``feature``'s entries named in ``floors`` to at least their floor, in place.

    Returns:
        ``{entry: (old std, new std)}`` for the entries that changed.

    Raises:
        ValueError: ``feature`` is not a vector feature of the dataset, an entry of ``floors`` is not
            one of its names, or the statistics do not have one std per name (the file is named).
    """
    root = Path(root)
    info = json.loads((root / INFO_PATH).read_text())
    names = (info["features"].get(feature) or {}).get("names")
    if not isinstance(names, list):
        raise ValueError(f"{root / INFO_PATH}: {feature!r} is not a feature with named entries")
    unknown = sorted(set(floors) - set(names))
    if unknown:
        raise ValueError(f"{root / INFO_PATH}: {feature!r} has no entries {unknown}")
    stats_path = root / STATS_PATH
    stats = json.loads(stats_path.read_text())
    std = (stats.get(feature) or {}).get("std")
    if not isinstance(std, list) or len(std) != len(names):
        raise ValueError(f"{stats_path}: {feature!r} has no std per entry ({len(names)} names)")
    changed = {}
    for key, floor in floors.items():
        index = names.index(key)
        if std[index] < floor:
            changed[key] = (float(std[index]), float(floor))
            std[index] = float(floor)
    stats_path.write_text(json.dumps(stats, indent=4))
    return changed
