"""Reading back what a test wrote to an ``.rrd`` file, with the Rerun SDK's own reader."""

from __future__ import annotations

import numpy as np


def read_column(path, entity: str, component: str = "Scalars", timeline: str = "time", store=None):
    """(times on ``timeline``, values) of ``entity``'s ``component`` (the first column whose name
    holds it), time-ordered; durations in s. Static chunks (series names) are skipped."""
    import pyarrow.compute as pc
    import rerun.experimental as rx

    reader = rx.RrdReader(str(path))
    times, values = [], []
    for chunk in reader.store(store=store).stream().filter(content=entity).to_chunks():
        batch = chunk.to_record_batch()
        names = batch.schema.names
        column = next((name for name in names if component in name and ":" in name), None)
        if column is None or timeline not in names:
            continue
        time = batch.column(names.index(timeline))
        times.append(time.cast("int64").to_numpy() * (1e-9 if "duration" in str(time.type) else 1))
        data = batch.column(names.index(column))
        values.append(np.asarray(pc.list_flatten(data)) if "list" in str(data.type) else np.asarray(data))
    if not times:
        return np.empty(0), np.empty(0)
    time, value = np.concatenate(times), np.concatenate(values)
    order = np.argsort(time, kind="stable")
    return time[order], value[order]


def read_scalars(path, entity: str) -> tuple[np.ndarray, np.ndarray]:
    """(time s, values) of a scalar entity."""
    return read_column(path, entity)


def entities(path) -> set[str]:
    """Every entity path of the file's recording."""
    import rerun.experimental as rx

    return {
        line.split(" ", 1)[0]
        for line in rx.RrdReader(str(path)).store().summary().splitlines()
        if line.startswith("/")
    }
