"""Small argument checks shared by the pipeline stages (numpy only)."""

from __future__ import annotations

import math
from dataclasses import fields
from typing import Any, Callable, TypeVar

import numpy as np

T = TypeVar("T")


def unit_vector(v: Any, name: str = "up") -> np.ndarray | None:
    """None, or `v` as a unit (3,) float64 vector; ValueError naming `name` otherwise."""
    if v is None:
        return None
    try:
        u = np.asarray(v, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a (3,) vector or None; got {v!r}") from None
    if u.shape != (3,):
        raise ValueError(f"{name} must have shape (3,); got shape {u.shape}")
    norm = float(np.linalg.norm(u))
    if not math.isfinite(norm) or norm < 1e-9:
        raise ValueError(f"{name} must be a finite non-zero 3-vector; got {u.tolist()}")
    return u / norm


def count_at_least_one(value: Any, name: str) -> int:
    """`value` as an int >= 1 (not a bool); ValueError naming `name` otherwise."""
    if not isinstance(value, int) or isinstance(value, bool) or value < 1:
        raise ValueError(f"{name} must be an integer >= 1; got {value!r}")
    return value


def check_numbers(obj: Any, names, *, gt: float | None = None, ge: float | None = None,
                  lt: float | None = None, le: float | None = None) -> None:
    """Each field `names` of dataclass `obj` a finite real number (not a bool) within the
    bounds given (> gt, >= ge, < lt, <= le); ValueError naming `<Class>.<field>`, the
    bounds and the value otherwise."""
    for name in names:
        v = getattr(obj, name)
        ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
        ok = ok and (gt is None or v > gt) and (ge is None or v >= ge) \
            and (lt is None or v < lt) and (le is None or v <= le)
        if not ok:
            bound = " and ".join(f"{op} {b}" for op, b in
                                 ((">", gt), (">=", ge), ("<", lt), ("<=", le)) if b is not None)
            raise ValueError(f"{type(obj).__name__}.{name} must be {bound}; got {v!r}")


def coerce_config(schema: type[T], cfg: Any, validate: Callable[[T], None]) -> T:
    """Accept a `schema` instance (re-validated: plain dataclasses can be mutated), None
    (defaults) or any mapping such as an OmegaConf DictConfig (unknown keys are errors)."""
    if cfg is None:
        return schema()
    if isinstance(cfg, schema):
        validate(cfg)
        return cfg
    try:
        items = dict(cfg)
    except (TypeError, ValueError):
        raise ValueError(
            f"cfg must be a {schema.__name__} or a mapping; got {type(cfg).__name__}") from None
    unknown = sorted(set(items) - {f.name for f in fields(schema)})
    if unknown:
        raise ValueError(f"cfg has unknown {schema.__name__} fields: {unknown}")
    return schema(**items)
