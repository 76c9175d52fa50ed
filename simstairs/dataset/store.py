"""Reading a generated dataset folder (shards + manifest + dataset.yaml), checked whole.

A folder that `simstairs generate` finished holds dataset.yaml (its n and shard_size),
shard-00000.npz .. shard-{K-1}.npz with K = ceil(n / shard_size), and manifest.csv (written
last: one row per sample, indices 0 .. n-1, and the shard of each). `check_dataset` compares
the folder with them: a missing or gapped shard, a missing manifest (an interrupted run) or
a manifest that disagrees is an error naming what is missing, unless `allow_partial` (then
what is there is used, with a note saying what is not).
"""

from __future__ import annotations

import csv
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

from simstairs.dataset.format import Sample, ShardError, read_shard

_SHARD = re.compile(r"^shard-(\d{5,})\.npz$")


@dataclass(frozen=True)
class DatasetCheck:
    """What `check_dataset` found in a folder.

    n: samples the dataset should have (dataset.yaml; None without one), shard_size (None
    likewise), shards: the shard numbers present (sorted), missing: those absent,
    manifest: (index, shard) of each manifest row in order (None without a manifest),
    notes: what is incomplete (empty for a complete folder)."""

    root: Path
    n: int | None
    shard_size: int | None
    shards: tuple[int, ...]
    missing: tuple[int, ...]
    manifest: tuple[tuple[int, int], ...] | None
    notes: tuple[str, ...] = field(default=())

    @property
    def complete(self) -> bool:
        return not self.notes


def _read_yaml(path: Path) -> dict:
    import yaml

    try:
        d = yaml.safe_load(path.read_text())
    except Exception as e:  # yaml.YAMLError, OSError, UnicodeDecodeError
        raise ShardError(f"{path}: unreadable dataset.yaml ({type(e).__name__}: {e})") from e
    if not isinstance(d, dict):
        raise ShardError(f"{path}: not a simstairs dataset.yaml (no mapping)")
    return d


def _shard_name(k: int) -> str:
    return f"shard-{k:05d}.npz"


def _names(ks, limit: int = 6) -> str:
    ks = list(ks)
    s = ", ".join(_shard_name(k) for k in ks[:limit])
    return s + (f" and {len(ks) - limit} more" if len(ks) > limit else "")


def check_dataset(folder: str | os.PathLike, allow_partial: bool = False) -> DatasetCheck:
    """Check a dataset folder against its dataset.yaml (n, shard_size) and manifest.csv.

    Raises ShardError naming the folder and what is missing or inconsistent (a missing or
    gapped shard, no manifest after the shards, manifest rows that disagree with n or the
    shards), unless `allow_partial`, which returns the check with `notes` saying what is
    missing. A folder without dataset.yaml (shards put together by hand) is checked for gaps
    in the shard numbers and against its manifest, if any."""
    root = Path(folder)
    if not root.is_dir():
        raise ShardError(f"{root}: no such dataset folder")
    shards = sorted(int(m.group(1)) for p in root.iterdir() if (m := _SHARD.match(p.name)))
    meta = root / "dataset.yaml"
    n = shard_size = None
    if meta.is_file():
        d = _read_yaml(meta)
        cfg = d.get("config") if isinstance(d.get("config"), dict) else {}
        n, shard_size = d.get("n", cfg.get("n")), cfg.get("shard_size")
        if not (isinstance(n, int) and isinstance(shard_size, int) and n >= 1 and shard_size >= 1):
            raise ShardError(f"{meta}: no valid n and config.shard_size (got n={n!r}, "
                             f"shard_size={shard_size!r})")
    if not shards:
        what = f" (dataset.yaml says n={n})" if n else ""
        raise ShardError(f"{root}: no shard-*.npz files{what} (not a simstairs dataset folder, "
                         f"or its generation wrote no shard yet)")
    notes: list[str] = []
    if n is not None:
        expected = range(math.ceil(n / shard_size))
        extra = sorted(set(shards) - set(expected))
        if extra:
            raise ShardError(f"{root}: {_names(extra)} beyond the {len(expected)} shards of "
                             f"dataset.yaml's n={n}, shard_size={shard_size}")
    else:
        expected = range(shards[-1] + 1)
    missing = tuple(k for k in expected if k not in set(shards))
    if missing:
        first = missing[0]
        samples = ""
        if shard_size is not None:
            samples = f" (samples {first * shard_size}-{min(n, (first + 1) * shard_size) - 1})"
        notes.append(f"{root}: {len(missing)} of {len(expected)} shards missing: "
                     f"{_names(missing)}{samples}")
    manifest = None
    mpath = root / "manifest.csv"
    if mpath.is_file():
        try:
            with open(mpath, newline="") as f:
                rows = [(int(r["index"]), int(r["shard"])) for r in csv.DictReader(f)]
        except (KeyError, ValueError, TypeError, csv.Error, OSError) as e:
            raise ShardError(f"{mpath}: unreadable manifest ({type(e).__name__}: {e})") from e
        manifest = tuple(rows)
        if n is not None and len(rows) != n:
            notes.append(f"{mpath}: {len(rows)} rows, dataset.yaml says n={n}")
        if [i for i, _ in rows] != list(range(len(rows))):
            raise ShardError(f"{mpath}: the index column is not 0 .. {len(rows) - 1} in order")
        in_manifest = {s for _, s in rows}
        absent = sorted(in_manifest - set(shards))
        if absent and not missing:
            notes.append(f"{root}: the manifest lists samples of {_names(absent)}, which "
                         f"are not in the folder")
        unlisted = sorted(set(shards) - in_manifest)
        if unlisted:
            raise ShardError(f"{mpath}: lists no sample of {_names(unlisted)} (the manifest "
                             f"is from another run?)")
    elif n is not None:
        notes.append(f"{root}: no manifest.csv (written when every shard is done: the "
                     f"generation was interrupted?)")
    if notes and not allow_partial:
        fix = ("re-run the same `simstairs generate` command to finish it (it resumes), or "
               "set allow_partial=true to use the samples that are there")
        raise ShardError(f"incomplete dataset: {'; '.join(notes)}; {fix}")
    return DatasetCheck(root, n, shard_size, tuple(shards), missing, manifest, tuple(notes))


class SimDataset:
    """Random access to the samples of a dataset folder (or a single shard file).

    A folder is checked whole first (`check_dataset`: an incomplete one is an error unless
    `allow_partial`; `notes` then says what is missing). `ds[i]` is the i-th sample present
    (0 .. len - 1, in shard order); `ds.by_index(k)` is the sample with manifest index k
    (its `meta["index"]`), which differs from `ds[k]` when shards are missing.
    Shards are read whole and the last one is cached, so sequential access reads each once.
    """

    def __init__(self, path: str | os.PathLike, allow_partial: bool = False):
        p = Path(path)
        self.check: DatasetCheck | None = None
        if p.is_file():
            self.shards = [p]
        elif p.is_dir():
            self.check = check_dataset(p, allow_partial=allow_partial)
            self.shards = [p / _shard_name(k) for k in self.check.shards]
        else:
            raise ShardError(f"{p}: no such dataset folder or shard file")
        self.root = p if p.is_dir() else p.parent
        self._counts: list[int] | None = None
        self._cache: tuple[int, list[Sample]] | None = None
        self._where: dict[int, tuple[int, int]] | None = None  # manifest index -> (shard i, pos)
        c = self.check
        if c is not None and c.manifest is not None:
            per: dict[int, list[int]] = {}
            for idx, s in c.manifest:
                per.setdefault(s, []).append(idx)
            pos = {k: i for i, k in enumerate(c.shards)}
            self._where = {idx: (pos[s], j) for s, idxs in per.items() if s in pos
                           for j, idx in enumerate(idxs)}
            self._counts = [len(per.get(k, [])) for k in c.shards]

    @property
    def notes(self) -> tuple[str, ...]:
        """What is missing from the folder (empty when complete or a single shard)."""
        return () if self.check is None else self.check.notes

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

    def by_index(self, index: int) -> Sample:
        """The sample whose manifest index (`meta["index"]`) is `index`; IndexError naming
        the missing shard when it holds it, or out of range."""
        c = self.check
        if c is None:  # a single shard file: its own positions
            return self[index]
        total = c.n if c.n is not None else (len(c.manifest) if c.manifest is not None else None)
        if total is not None and not 0 <= index < total:
            raise IndexError(f"index={index} out of range for a dataset of {total} samples")
        if self._where is not None:
            if index in self._where:
                i, j = self._where[index]
                return self._shard(i)[j]
        elif c.shard_size is not None:  # no manifest: generate's layout
            k, j = divmod(index, c.shard_size)
            if k in c.shards:
                return self._shard(c.shards.index(k))[j]
        else:
            return self[index]
        k = index // c.shard_size if c.shard_size else None
        where = f" (in {_shard_name(k)}, which is missing)" if k is not None else ""
        raise IndexError(f"{self.root}: sample index={index} is not in the folder{where}")

    def __iter__(self):
        for i in range(len(self.shards)):
            yield from self._shard(i)
