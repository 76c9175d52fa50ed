"""PNG figures (matplotlib with the Agg backend; no display needed)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np


def save_rgb(path: str | os.PathLike, img: np.ndarray) -> Path:
    """Write an (H, W, 3) uint8 image as PNG (atomically)."""
    from PIL import Image

    path = Path(path)
    tmp = path.with_name(f".{path.stem}.tmp{os.getpid()}.png")
    Image.fromarray(np.asarray(img, dtype=np.uint8)).save(tmp)
    os.replace(tmp, path)
    return path
