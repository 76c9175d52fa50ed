"""`simstairs view path=DATASET index=i out=view.png`: a picture of one sample."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from simstairs.dataset.store import SimDataset
from simstairs.io.files import check_writable_file
from simstairs.viz import view_cloud


@dataclass
class ViewConfig:
    path: str = "dataset"
    #: the sample's index in the dataset (its manifest index, `meta["index"]`)
    index: int = 0
    #: PNG to write; empty: view-<index>.png inside the dataset folder
    out: str = ""
    #: use an incomplete dataset folder (missing shards, no manifest); else it is an error
    allow_partial: bool = False


def run(cfg: ViewConfig) -> dict[str, Path]:
    ds = SimDataset(cfg.path, allow_partial=cfg.allow_partial)
    out = Path(cfg.out) if cfg.out else ds.root / f"view-{cfg.index:05d}.png"
    check_writable_file(out, "out")
    s = ds.by_index(cfg.index)
    out.parent.mkdir(parents=True, exist_ok=True)
    m = s.meta
    title = (f"sample {m['index']}: {m['spec']['kind']}, {m['spec']['num_steps']} rises, "
             f"{s.cloud.approach} (stand k={s.cloud.stand_k}), "
             f"{s.cloud.num_visible_treads} visible treads")
    res: dict = {"png": view_cloud(out, s.cloud, title=title)}
    for i, n in enumerate(ds.notes):
        res[f"note{i + 1 if len(ds.notes) > 1 else ''}"] = n
    return res
