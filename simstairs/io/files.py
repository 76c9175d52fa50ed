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


def _fsync_dir(folder: Path) -> None:
    """Make a rename inside `folder` durable (POSIX; a no-op where folders cannot be opened)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:  # e.g. Windows: folders cannot be opened, renames are durable there
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def temp_path(path: str | os.PathLike) -> Path:
    """The temporary name `atomic_write_bytes` writes `path` under (`.NAME.tmpPID`)."""
    path = Path(path)
    return path.with_name(f".{path.name}.tmp{os.getpid()}")


def atomic_write_bytes(path: str | os.PathLike, data: bytes, *, durable: bool = True) -> Path:
    """Write `data` to `path` so that `path` is never seen half-written: write a temporary
    file beside it, fsync it, rename it to `path`, then fsync the folder (so a power loss
    after the rename cannot leave a renamed, empty file). On any error the temporary file
    is removed and `path` is untouched. durable=False skips the two fsyncs."""
    path = Path(path)
    if path.is_dir():
        raise IsADirectoryError(21, "is a folder, not a file", str(path))
    tmp = temp_path(path)
    try:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            if durable:
                os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            tmp.unlink()
        except OSError:
            pass
        raise
    if durable:
        _fsync_dir(path.parent)
    return path


def _pid_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):  # exists (another user's), or cannot tell
        return True
    return True


def remove_stale_temps(folder: str | os.PathLike, pattern: str = ".*.tmp*", *,
                       only_dead: bool = True) -> list[Path]:
    """Remove the temporary files (`atomic_write_bytes`' `.NAME.tmpPID`) matching `pattern`
    in `folder`; returns the paths removed. only_dead: keep those whose process is alive
    (this one, or a writer still running); False: remove all but this process's own (for a
    folder only one command writes, where a killed writer's pid may have been reused)."""
    removed = []
    for p in Path(folder).glob(pattern):
        _, _, pid = p.name.rpartition(".tmp")
        if not p.is_file() or not pid.isdigit() or int(pid) == os.getpid():
            continue
        if only_dead and _pid_alive(int(pid)):
            continue
        try:
            p.unlink()
            removed.append(p)
        except OSError:
            pass
    return removed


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


def check_writable_file(path: str | os.PathLike, field_name: str = "out") -> Path:
    """Check, before any computation, that a file can be written at `path` (creating nothing):
    not a folder, and its nearest existing parent a writable folder (missing parents are made
    when the file is written). ValueError naming the field and the value otherwise."""
    p = Path(path)
    if not str(path):
        raise ValueError(f"{field_name}= must name a file, got ''")
    if p.is_dir():
        raise ValueError(f"{field_name}={str(path)!r} is a folder; give a file name (e.g. "
                         f"{str(p / 'model.json')!r})")
    parent = p.parent if str(p.parent) else Path(".")
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise ValueError(f"{field_name}={str(path)!r} cannot be written: {str(parent)!r} is a "
                         f"file, not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ValueError(f"{field_name}={str(path)!r} cannot be written: no write permission "
                         f"in {str(parent)!r}")
    if p.exists() and not os.access(p, os.W_OK) and not os.access(p.parent, os.W_OK):
        raise ValueError(f"{field_name}={str(path)!r} cannot be written: no permission")
    return p
