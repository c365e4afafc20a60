"""Control-rate telemetry: a preallocated log of every tick, saved per episode as ``.npz``.

File layout (docs/ARCHITECTURE.md, "Telemetry log"): ``t`` (N,) s since the episode's first
frame; ``x_d``, ``xd_d``, ``xdd_d``, ``x``, ``xd``, ``wrench``, ``command`` (N, 6);
``limit_flags`` (N,) int (bits of :class:`lerobot_ff.control.safety.Limit`); ``gripper_d`` (N,).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lerobot_ff.contracts import TELEMETRY_VECTOR_FIELDS as VECTOR_FIELDS


class TelemetryLog:
    """Append-only log in preallocated chunks of ``chunk_rows`` ticks.

    Appending copies into the current chunk; a new chunk is allocated only when one fills
    (every ``chunk_rows`` ticks, ~8 s at 500 Hz by default). With ``max_rows`` set, the oldest
    chunks are dropped so that at most ``max_rows`` rows are held (counted in
    :attr:`dropped_rows`): the log is then a ring buffer.
    """

    def __init__(self, chunk_rows: int = 4096, max_rows: int | None = None):
        if chunk_rows < 1:
            raise ValueError(f"chunk_rows must be >= 1, got {chunk_rows}")
        if max_rows is not None and max_rows < chunk_rows:
            raise ValueError(f"max_rows ({max_rows}) must be >= chunk_rows ({chunk_rows}) or None")
        self.chunk_rows = int(chunk_rows)
        self.max_rows = max_rows
        self.dropped_rows = 0
        self._chunks: list[dict[str, np.ndarray]] = [self._new_chunk()]
        self._row = 0  # next free row in the last chunk

    def _new_chunk(self) -> dict[str, np.ndarray]:
        n = self.chunk_rows
        # One (n, 7, 6) block for the vector fields: a tick is one row store, not seven.
        chunk = {"vectors": np.zeros((n, len(VECTOR_FIELDS), 6))}
        chunk["t"] = np.zeros(n)
        chunk["limit_flags"] = np.zeros(n, dtype=np.int64)
        chunk["gripper_d"] = np.zeros(n)
        return chunk

    def __len__(self) -> int:
        return (len(self._chunks) - 1) * self.chunk_rows + self._row

    def append(
        self,
        t: float,
        x_d: np.ndarray,
        xd_d: np.ndarray,
        xdd_d: np.ndarray,
        x: np.ndarray,
        xd: np.ndarray,
        wrench: np.ndarray,
        command: np.ndarray,
        limit_flags: int,
        gripper_d: float,
    ) -> None:
        """Record one tick (time in s on the driver clock; arrays (6,))."""
        if self._row == self.chunk_rows:
            self._chunks.append(self._new_chunk())
            self._row = 0
            while self.max_rows is not None and len(self._chunks) * self.chunk_rows > self.max_rows:
                self._chunks.pop(0)
                self.dropped_rows += self.chunk_rows
        chunk, row = self._chunks[-1], self._row
        chunk["vectors"][row] = (x_d, xd_d, xdd_d, x, xd, wrench, command)  # VECTOR_FIELDS order
        chunk["t"][row] = t
        chunk["limit_flags"][row] = limit_flags
        chunk["gripper_d"][row] = gripper_d
        self._row = row + 1

    def arrays(self, t0: float = 0.0, since: float | None = None) -> dict[str, np.ndarray]:
        """All rows (with ``since``: those with ``t >= since``, s on the driver clock, copying only
        the chunks that hold them) as new arrays, ``t`` shifted to seconds since ``t0`` (s)."""
        # Read the chunk list and row count once: a tick appending meanwhile (another thread)
        # must not leave the fields with different lengths.
        chunks, rows = list(self._chunks), self._row
        if since is not None:
            while len(chunks) > 1 and chunks[0]["t"][-1] < since:
                chunks.pop(0)
        joined = {}
        for name in chunks[0]:
            parts = [chunk[name] for chunk in chunks[:-1]] + [chunks[-1][name][:rows]]
            joined[name] = np.concatenate(parts)
        vectors = joined.pop("vectors")
        out = {name: np.ascontiguousarray(vectors[:, k]) for k, name in enumerate(VECTOR_FIELDS)}
        out.update(joined)
        if since is not None:
            keep = out["t"] >= since
            out = {name: values[keep] for name, values in out.items()}
        out["t"] = out["t"] - t0
        return out

    def save(self, path: str | Path, t0: float = 0.0) -> Path:
        """Write the log as ``.npz`` (parents created); returns the path."""
        return save_rows(path, self.arrays(t0))


def save_rows(path: str | Path, rows: dict[str, np.ndarray]) -> Path:
    """Write telemetry rows (the fields of :meth:`TelemetryLog.arrays`) as one ``.npz`` (parents
    created); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("wb") as f:
        np.savez(f, **rows)
    return path
