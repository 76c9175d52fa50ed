"""Small argument and config checks shared by the pipeline stages (numpy only).

Each check raises ValueError naming the field (`name`, or `<owner>.<field>` for the checks of
a dataclass's fields) and the value received:

    check_int(v, "workers")                     workers must be an integer >= 1, got 0
    check_number(v, "x_m", gt=0)                x_m must be a finite number > 0, got -1
    check_number(v, "p", ge=0, le=1)            p must be in [0, 1], got 2
    check_pair(r, "height_m")                   height_m must be [lo, hi] with lo <= hi, got ...
    check_weights(w, "presets", allowed=...)    presets['x'] must be a weight >= 0, got -1
    check_ints(cfg, ("n", "k"))                 GenerateConfig.n must be an integer >= 1, got 0
    check_numbers(cfg, ("a_m", "b_m"), gt=0)    ModelingConfig.a_m must be a finite number > 0, ...
"""

from __future__ import annotations

import math
from dataclasses import fields
from numbers import Integral, Real
from typing import Any, Callable, Iterable, Mapping, Sequence, TypeVar

import numpy as np

T = TypeVar("T")


def is_real(v: Any) -> bool:
    """A real number (Python or numpy), not a bool and not NaN (infinities are real)."""
    return isinstance(v, Real) and not isinstance(v, (bool, np.bool_)) and not math.isnan(v)


def _bounds(gt, ge, lt, le) -> str:
    """"> 0", ">= 0", "< 1" (one side given) or "[0, 1)" style (both sides)."""
    lo = ("(", gt) if gt is not None else ("[", ge) if ge is not None else None
    hi = (")", lt) if lt is not None else ("]", le) if le is not None else None
    if lo and hi:
        return f"{lo[0]}{lo[1]}, {hi[1]}{hi[0]}"
    ops = [f"{op} {b}" for op, b in ((">", gt), (">=", ge), ("<", lt), ("<=", le)) if b is not None]
    return " and ".join(ops)


def check_number(value: Any, name: str, *, gt: float | None = None, ge: float | None = None,
                 lt: float | None = None, le: float | None = None, finite: bool = True,
                 allow_none: bool = False, unit: str = "") -> Any:
    """`value` if it is a real number (not a bool, not NaN; finite unless `finite=False`)
    within the bounds given (> gt, >= ge, < lt, <= le), or None with `allow_none`.
    ValueError otherwise: "<name> must be a finite number > 0, got -1", or with both
    bounds "<name> must be in [0, 1), got 2" (`unit`, e.g. " degrees", follows the bounds)."""
    if value is None and allow_none:
        return None
    ok = is_real(value) and (not finite or math.isfinite(value)) \
        and (gt is None or value > gt) and (ge is None or value >= ge) \
        and (lt is None or value < lt) and (le is None or value <= le)
    if not ok:
        b = _bounds(gt, ge, lt, le)
        two_sided = (gt is not None or ge is not None) and (lt is not None or le is not None)
        what = f"in {b}" if two_sided else \
            f"a {'finite ' if finite else ''}number{' ' + b if b else ''}"
        none = "None or " if allow_none else ""
        raise ValueError(f"{name} must be {none}{what}{unit}, got {value!r}")
    return value


def check_cam_height(value: Any) -> float | None:
    """`value`, a camera's height above the surface the robot stands on (m, a real number
    > 0, finite), or None; ValueError naming `cam_height_m` otherwise."""
    if value is not None and not (is_real(value) and math.isfinite(value) and value > 0):
        raise ValueError(f"cam_height_m must be a finite height > 0 (m) or None; got "
                         f"{value!r}")
    return value


def check_int(value: Any, name: str, *, ge: int = 1, le: int | None = None,
              note: str = "") -> int:
    """`value` if it is an integer (Python or numpy, not a bool) >= ge (and <= le); ValueError
    "<name> must be an integer >= 1<note>, got 0" otherwise."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, Integral) or value < ge \
            or (le is not None and value > le):
        what = f">= {ge}" if le is None else f"in [{ge}, {le}]"
        raise ValueError(f"{name} must be an integer {what}{note}, got {value!r}")
    return value


def count_at_least_one(value: Any, name: str) -> int:
    """`value` as an int >= 1 (not a bool); ValueError naming `name` otherwise."""
    return check_int(value, name, ge=1)


def _owner(obj: Any, owner: str | None) -> str:
    return type(obj).__name__ if owner is None else owner


def check_ints(obj: Any, names: Iterable[str], *, ge: int = 1, owner: str | None = None) -> None:
    """`check_int` of each field `names` of `obj`, named `<owner>.<field>` (owner: the class
    name unless given, e.g. "viewpoint" for a config nested under that key)."""
    for name in names:
        check_int(getattr(obj, name), f"{_owner(obj, owner)}.{name}", ge=ge)


def check_numbers(obj: Any, names: Iterable[str], *, gt: float | None = None,
                  ge: float | None = None, lt: float | None = None, le: float | None = None,
                  finite: bool = True, owner: str | None = None, unit: str = "") -> None:
    """`check_number` of each field `names` of dataclass `obj`, named `<owner>.<field>`."""
    for name in names:
        check_number(getattr(obj, name), f"{_owner(obj, owner)}.{name}", gt=gt, ge=ge, lt=lt,
                     le=le, finite=finite, unit=unit)


def check_pair(value: Any, name: str, *, ge: float | None = None,
               unit: str = "") -> tuple[float, float]:
    """`value` as a (lo, hi) pair of finite numbers with lo <= hi (and ge <= lo); ValueError
    "<name> must be [lo, hi] with lo <= hi, got ..." otherwise."""
    ok = isinstance(value, (Sequence, np.ndarray)) and not isinstance(value, (str, bytes))
    ok = ok and len(value) == 2 and all(is_real(x) and math.isfinite(x) for x in value)
    ok = ok and value[0] <= value[1] and (ge is None or value[0] >= ge)
    if not ok:
        cond = "lo <= hi" if ge is None else f"{ge} <= lo <= hi"
        raise ValueError(f"{name} must be [lo, hi] with {cond}{unit}, got {value!r}")
    return float(value[0]), float(value[1])


def check_weights(weights: Any, name: str, allowed: Iterable[str] | None = None,
                  what: str = "key") -> dict[str, float]:
    """A mapping key -> finite weight >= 0, not all 0, its keys among `allowed` (when given);
    ValueError naming `name` (and the key) and the value otherwise. Returns a plain dict."""
    if not isinstance(weights, Mapping):
        raise ValueError(f"{name} must be a mapping {what} -> weight, got {weights!r}")
    w = dict(weights)
    known = None if allowed is None else tuple(allowed)
    for k, v in w.items():
        if known is not None and k not in known:
            raise ValueError(f"{name}: unknown {what} {k!r}; known: {', '.join(map(str, known))}")
        if not (is_real(v) and math.isfinite(v) and v >= 0):
            raise ValueError(f"{name}[{k!r}] must be a weight >= 0, got {v!r}")
    if w and sum(w.values()) <= 0:
        raise ValueError(f"{name} must not all weigh 0, got {w!r}")
    return w


def check_points(points: Any, name: str = "points", *, finite: bool = False) -> np.ndarray:
    """`points` as an (N, 3) float64 array; ValueError naming `name` for values that are not
    numbers, another shape, or (with `finite`) rows holding NaN or inf."""
    try:
        pts = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a numeric (N, 3) array, got "
                         f"{type(points).__name__}: {exc}") from None
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"{name} must have shape (N, 3), got shape {pts.shape}")
    if finite:
        bad = ~np.isfinite(pts).all(axis=1)
        if bad.any():
            rows = np.flatnonzero(bad)
            raise ValueError(f"{name} must be finite, got {rows.size} rows with NaN/inf "
                             f"(first at row {int(rows[0])}: {pts[rows[0]].tolist()})")
    return pts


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
