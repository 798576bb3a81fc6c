"""A value table too large to keep: checkpoints of the backward pass, rows recomputed.

The engine-state DP (hev_em.dp.engine_dp) stores V_k for every boundary k, engine state and
node; for a day at 0.05 % that is ~2.4 GB. Beyond a budget the backward pass keeps instead
its float64 state (the padded V_j and its node bounds) at every K-th boundary j and the
rows of the last segment it filled (boundaries 0..K-1). A row of another segment is served
by running the same backward stages again from the segment's checkpoint, into one buffer
of K rows: the same code on the same floats, so every row, float32 rounding and per-stage
base is the one the full table would hold. The forward pass reads rows 1..N in order, so
each segment is recomputed once: the price is one more backward pass (less the kept
segment), the memory ceil(N / K) checkpoints plus K rows.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TypeVar

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
IntLike = TypeVar("IntLike", int, npt.NDArray[np.int64])

#: Default ceiling on the bytes a value table may hold before it is checkpointed.
ROWS_BUDGET_BYTES = 512 * 2**20

#: Fill rows k0..k1-1 of a buffer (index k - k0) from a copy of a checkpoint's padded V_k1.
Refill = Callable[[int, int, FloatArray, int, int, np.ndarray], None]


@dataclass(frozen=True)
class Checkpoint:
    """The backward pass's state at boundary j: padded V_j (float64) and its node bounds."""

    vpad: FloatArray
    b_lo: int
    b_hi: int


def segment_rows(n: int, row_bytes: int, ckpt_bytes: int, budget_bytes: int) -> int:
    """K, the rows per segment: the largest whose checkpoints and buffer fit the budget (the
    fewest rows to recompute), or, when none fits, the K that stores the least."""
    k = np.arange(1, max(n, 1) + 1, dtype=np.int64)
    held = stored_bytes(max(n, 1), k, row_bytes, ckpt_bytes)
    fits = k[held <= budget_bytes]
    return int(fits[-1]) if fits.size else int(k[np.argmin(held)])


def stored_bytes(n: int, k_rows: IntLike, row_bytes: int, ckpt_bytes: int) -> IntLike:
    """Checkpoints at ceil(N / K) boundaries, a buffer of K rows and the terminal row."""
    return -(-n // k_rows) * ckpt_bytes + (k_rows + 1) * row_bytes


class CheckpointedRows:
    """rows[k] (and rows[k, ...]) of a table of N + 1 rows, served from checkpoints.

    An int index gives a copy of row k (the buffer is reused by the next segment); any
    other index, or np.asarray, builds the whole table (for tests of small problems).
    """

    def __init__(
        self,
        n: int,
        k_rows: int,
        row_shape: tuple[int, ...],
        dtype: type[np.floating],
        refill: Refill,
    ) -> None:
        self.n, self.k_rows, self.row_shape = n, k_rows, row_shape
        self.dtype = np.dtype(dtype)
        self.refill = refill
        self.checkpoints: dict[int, Checkpoint] = {}
        self.buffer = np.empty((k_rows, *row_shape), dtype=dtype)
        self.last = np.empty(row_shape, dtype=dtype)  # row N, the terminal values
        self.segment = 0  # the segment the buffer holds (the backward pass fills 0 last)
        self.recomputed = 0  # segments recomputed so far

    @property
    def shape(self) -> tuple[int, ...]:
        return (self.n + 1, *self.row_shape)

    def __len__(self) -> int:
        return self.n + 1

    def is_checkpoint(self, j: int) -> bool:
        """Boundaries j whose state the backward pass keeps: every K-th one, and N."""
        return j == self.n or (j > 0 and j % self.k_rows == 0)

    def keep(self, j: int, vpad: FloatArray, b_lo: int, b_hi: int) -> None:
        self.checkpoints[j] = Checkpoint(vpad.copy(), b_lo, b_hi)

    def slot(self, k: int) -> np.ndarray:
        """Where the backward pass writes row k (row N: its own; others: the buffer)."""
        return self.last if k == self.n else self.buffer[k % self.k_rows]

    @property
    def nbytes(self) -> int:
        """What is stored: checkpoints, the buffer and the terminal row."""
        held = sum(c.vpad.nbytes for c in self.checkpoints.values())
        return held + self.buffer.nbytes + self.last.nbytes

    def row(self, k: int) -> np.ndarray:
        """Row k as stored (a view into the buffer: valid until another segment is read)."""
        if k < 0:
            k += self.n + 1
        if not 0 <= k <= self.n:
            raise IndexError(f"row {k} of a table of {self.n + 1} rows")
        if k == self.n:
            return self.last
        seg = k // self.k_rows
        if seg != self.segment:
            k0, k1 = seg * self.k_rows, min((seg + 1) * self.k_rows, self.n)
            ck = self.checkpoints[k1]
            self.refill(k0, k1, ck.vpad.copy(), ck.b_lo, ck.b_hi, self.buffer)
            self.segment = seg
            self.recomputed += 1
        return self.buffer[k % self.k_rows]

    def __getitem__(self, key: object) -> np.ndarray:
        if isinstance(key, (int, np.integer)):
            return self.row(int(key)).copy()
        if isinstance(key, tuple) and key and isinstance(key[0], (int, np.integer)):
            return np.array(self.row(int(key[0]))[key[1:]])
        return np.asarray(self)[key]  # type: ignore[call-overload]

    def __array__(self, dtype: npt.DTypeLike | None = None, copy: bool | None = None) -> np.ndarray:
        out = np.empty(self.shape, dtype=self.dtype)
        for k in range(self.n + 1):
            out[k] = self.row(k)
        return out if dtype is None else out.astype(dtype)
