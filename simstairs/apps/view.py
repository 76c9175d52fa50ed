"""`simstairs view path=DATASET index=i out=view.png`: a picture of one sample."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from simstairs.dataset.store import SimDataset
from simstairs.viz import view_cloud


@dataclass
class ViewConfig:
    path: str = "dataset"
    index: int = 0
    #: PNG to write; empty: view-<index>.png inside the dataset folder
    out: str = ""


def run(cfg: ViewConfig) -> dict[str, Path]:
    ds = SimDataset(cfg.path)
    s = ds[cfg.index]
    out = Path(cfg.out) if cfg.out else ds.root / f"view-{cfg.index:05d}.png"
    out.parent.mkdir(parents=True, exist_ok=True)
    m = s.meta
    title = (f"sample {m['index']}: {m['spec']['kind']}, {m['spec']['num_steps']} rises, "
             f"{s.cloud.approach} (stand k={s.cloud.stand_k}), "
             f"{s.cloud.num_visible_treads} visible treads")
    return {"png": view_cloud(out, s.cloud, title=title)}
