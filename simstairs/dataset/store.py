"""Reading a generated dataset folder (shards + manifest + dataset.yaml)."""

from __future__ import annotations

import csv
import os
from pathlib import Path

from simstairs.dataset.format import Sample, ShardError, read_shard


class SimDataset:
    """Random access to the samples of a dataset folder (or a single shard file).

    Shards are read whole and the last one is cached, so sequential access reads each once.
    """

    def __init__(self, path: str | os.PathLike):
        p = Path(path)
        if p.is_file():
            self.shards = [p]
        elif p.is_dir():
            self.shards = sorted(p.glob("shard-*.npz"))
            if not self.shards:
                raise ShardError(f"{p}: no shard-*.npz files (not a simstairs dataset folder)")
        else:
            raise ShardError(f"{p}: no such dataset folder or shard file")
        self.root = p if p.is_dir() else p.parent
        self._counts: list[int] | None = None
        self._cache: tuple[int, list[Sample]] | None = None
        manifest = self.root / "manifest.csv"
        if p.is_dir() and manifest.is_file():
            with open(manifest, newline="") as f:
                rows = list(csv.DictReader(f))
            per = {}
            for r in rows:
                per[int(r["shard"])] = per.get(int(r["shard"]), 0) + 1
            if len(per) == len(self.shards):
                self._counts = [per[i] for i in sorted(per)]

    def _shard(self, i: int) -> list[Sample]:
        if self._cache is None or self._cache[0] != i:
            self._cache = (i, read_shard(self.shards[i]))
        return self._cache[1]

    def counts(self) -> list[int]:
        if self._counts is None:
            self._counts = [len(self._shard(i)) for i in range(len(self.shards))]
        return self._counts

    def __len__(self) -> int:
        return sum(self.counts())

    def __getitem__(self, index: int) -> Sample:
        n = len(self)
        if not -n <= index < n:
            raise IndexError(f"index={index} out of range for a dataset of {n} samples")
        index %= n
        for i, c in enumerate(self.counts()):
            if index < c:
                return self._shard(i)[index]
            index -= c
        raise AssertionError("unreachable")

    def __iter__(self):
        for i in range(len(self.shards)):
            yield from self._shard(i)
