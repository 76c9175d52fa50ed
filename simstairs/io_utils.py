"""Small file helpers: atomic writes (write under a temporary name, then rename)."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np


def _default(o: Any) -> Any:
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.floating,)):
        return float(o)
    if isinstance(o, (np.bool_,)):
        return bool(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    tmp.write_bytes(data)
    os.replace(tmp, path)
    return path


def write_json(path: str | os.PathLike, obj: Any) -> Path:
    """JSON with numpy values converted; NaN is refused (it is not JSON)."""
    text = json.dumps(obj, indent=1, default=_default, allow_nan=False)
    return atomic_write_bytes(path, text.encode())


def ensure_out_dir(out: str | os.PathLike, field_name: str = "out") -> Path:
    """Create `out` and check it is writable; a clear error naming the field otherwise."""
    p = Path(out)
    try:
        p.mkdir(parents=True, exist_ok=True)
        probe = p / f".write_probe{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as e:
        raise ValueError(f"{field_name}={str(out)!r} is not a writable folder: {e.strerror or e}") from e
    return p
