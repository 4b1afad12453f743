"""Work saved across calls by ``CompiledEngine(reuse=True)``: duplicate rows are scored once,
sequences already scored come from an LRU cache of result rows, and a new sequence resumes from
the segment-boundary record of its longest already simulated prefix.

A record (``params.REC_*`` after q and v) is the state at the first step of a segment and the
partial sums up to and including that sample, exactly as the rollout left them, so a resumed
rollout continues the same floating-point sums: results are bit-identical to scoring every row
from the start.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable

import numpy as np

from .params import RES_STOP

__all__ = ["ReuseCache"]

#: ``run(genes (R, K), starts (R, W), i0s (R,), store) -> (results (R, ·), records (R, K, W))``.
RunRows = Callable[[np.ndarray, np.ndarray, np.ndarray, bool], tuple[np.ndarray, np.ndarray]]


class ReuseCache:
    """Scored sequences (least recently used dropped first) and prefix records (a ring buffer,
    oldest overwritten) of one engine and one K.

    Args:
        results: result rows kept.
        records: segment-boundary records kept (``(2n + NREC)`` floats each plus a dict key).
    """

    def __init__(self, results: int, records: int):
        self.capacity_results = max(1, int(results))
        self.capacity_records = max(1, int(records))
        self.clear()

    def clear(self) -> None:
        """Forget every cached result and segment-boundary record."""
        self._results: OrderedDict[bytes, np.ndarray] = OrderedDict()
        self._prefix: dict[bytes, int] = {}
        self._slot_key: list[bytes | None] = []
        self._records: np.ndarray | None = None
        self._next_slot = 0

    @staticmethod
    def keys(genes: np.ndarray, n_psc: int) -> list[bytes]:
        """One key per row of ``genes (B, K)``; its first k·(len // K) bytes key the k-gene prefix."""
        small = genes.astype(np.uint8 if n_psc <= 256 else np.int64)
        return [row.tobytes() for row in small]

    def _store_records(self, keys: list[bytes], records: np.ndarray) -> None:
        """Keep ``records[i]`` under the prefix key ``keys[i]`` (ring buffer, oldest overwritten)."""
        if self._records is None:
            self._records = np.empty((self.capacity_records, records.shape[1]))
            self._slot_key = [None] * self.capacity_records
        cap = self.capacity_records
        if len(keys) > cap:
            keys, records = keys[-cap:], records[-cap:]
        slots = (self._next_slot + np.arange(len(keys))) % cap
        self._records[slots] = records
        prefix, slot_key = self._prefix, self._slot_key
        for key, slot in zip(keys, slots.tolist()):
            old = slot_key[slot]
            if old is not None and prefix.get(old) == slot:
                del prefix[old]
            slot_key[slot] = key
            prefix[key] = slot
        self._next_slot = int((self._next_slot + len(keys)) % cap)

    def score(
        self,
        genes: np.ndarray,
        n_psc: int,
        boundaries: np.ndarray,
        N: int,
        fresh: np.ndarray,
        width: int,
        run: RunRows,
        stats: dict[str, int],
    ) -> np.ndarray:
        """The result rows ``(B, width)`` of the validated population ``genes (B ≥ 1, K)``.

        Args:
            n_psc: number of PSCs (the key width). boundaries: first step of each segment (K,).
            N: number of steps. fresh: the start record at sample 0. width: of a result row.
            run: simulates rows from their start records (``RunRows``).
            stats: the engine's work counters, updated.
        """
        B, K = genes.shape
        keys = self.keys(genes, n_psc)
        step = len(keys[0]) // K
        first: dict[bytes, int] = {}
        for b, key in enumerate(keys):
            first.setdefault(key, b)
        stats["unique"] += len(first)
        out = np.empty((B, width))
        todo = []
        for key, b in first.items():
            hit = self._results.get(key)
            if hit is not None:
                self._results.move_to_end(key)
                out[b] = hit
                stats["cached"] += 1
            else:
                todo.append(b)
        if todo:
            rows = np.array(todo, dtype=np.int64)
            starts = np.empty((rows.size, fresh.shape[0]))
            i0s = np.zeros(rows.size, dtype=np.int64)
            for r, b in enumerate(rows):
                key = keys[b]
                starts[r] = fresh
                for k in range(K - 1, 0, -1):  # the longest cached prefix (k genes)
                    slot = self._prefix.get(key[: k * step])
                    if slot is not None:
                        assert self._records is not None  # a prefix is stored with its record
                        starts[r] = self._records[slot]
                        i0s[r] = boundaries[k]
                        break
            res, recs = run(genes[rows], starts, i0s, True)
            ends = np.minimum(res[:, RES_STOP] + 1, N)
            stats["simulated"] += rows.size
            stats["resumed"] += int(np.count_nonzero(i0s))
            stats["steps_simulated"] += int(np.maximum(ends - i0s, 0).sum())
            stats["steps_saved"] += int(np.minimum(i0s, ends).sum())
            new_keys: list[bytes] = []
            new_rows: list[int] = []
            new_ks: list[int] = []
            for r, b in enumerate(rows):
                key = keys[b]
                out[b] = res[r]
                self._results[key] = res[r].copy()
                k0 = int(np.searchsorted(boundaries, i0s[r], side="right"))
                new_keys.extend(key[: k * step] for k in range(max(k0, 1), K))
                new_rows.extend([r] * (K - max(k0, 1)))
                new_ks.extend(range(max(k0, 1), K))
            if new_keys:
                self._store_records(new_keys, recs[np.array(new_rows), np.array(new_ks)])
            while len(self._results) > self.capacity_results:
                self._results.popitem(last=False)
        for b, key in enumerate(keys):
            out[b] = out[first[key]]
        return out
