"""Optional refinements of the modeling core, listed in order in config (as `augment` lists
transforms): each entry is a `name` plus the fields of that refinement's config dataclass.

    name      config          what it does (after the measurement correction)
    complete  CompleteConfig  looks for the treads the labels missed where the flight puts
                              them (`completion.missing_treads`): a gap in the step indices,
                              and a step 1 the labels missed when the camera's height is
                              known; a found tread has label 0
    grow      GrowConfig      extends each tread over the unlabelled points of its own plane
                              that connect to its inliers across the flight
                              (`growing.grow_treads`): a segmenter that labels part of a far
                              tread moves its centre and shortens its nosing

In YAML:

    modeling:
      refine:
        - {name: complete}
        - {name: grow, min_extension_m: 0.2}

`build_refinements(list)` validates every entry (unknown name or field -> ValueError naming
it) and returns [(name, config)] in order. Their measured effect is in docs/decisions.md.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

from simstairs.validation import check_numbers

__all__ = ["CompleteConfig", "GrowConfig", "REFINEMENTS", "build_refinements",
           "default_refine"]


@dataclass(frozen=True)
class CompleteConfig:
    """`complete`: the points within min(band_frac x rise, band_max_m) of the height the
    flight predicts, within the treads' lateral extent (5-95 %) widened by lateral_margin_m
    and half a going of the predicted position along the flight; their largest connected
    patch (cell_m cells) must hold min_points (the core's), reach min_depth_frac of the
    going along the flight (not a riser's strip), belong to no flat surface deeper than a
    tread (StairPriors.tread_depth_max_m), and not run on towards the robot at the same
    height (fewer free points over front_m beyond its near edge than front_frac x its own
    density: a floor or landing does)."""

    band_frac: float = 0.35
    band_max_m: float = 0.05
    lateral_margin_m: float = 0.1
    cell_m: float = 0.08
    min_depth_frac: float = 0.25
    front_m: float = 0.25
    front_frac: float = 0.3

    def __post_init__(self) -> None:
        check_numbers(self, ("cell_m",), gt=0)
        check_numbers(self, [f.name for f in fields(self)], ge=0)


@dataclass(frozen=True)
class GrowConfig:
    """`grow`: points within band_m of the tread's plane, connected to its inliers through
    occupied cell_m cells in the (lateral, forward) plane (8-connected), within the
    inliers' forward extent widened by forward_margin_m; a tread grows only when they widen
    it by at least min_extension_m (a tread labelled across gains only stray points)."""

    band_m: float = 0.02
    cell_m: float = 0.08
    forward_margin_m: float = 0.0
    min_extension_m: float = 0.15

    def __post_init__(self) -> None:
        check_numbers(self, ("band_m", "cell_m"), gt=0)
        check_numbers(self, [f.name for f in fields(self)], ge=0)


REFINEMENTS: dict[str, type] = {"complete": CompleteConfig, "grow": GrowConfig}


def default_refine() -> list[dict[str, Any]]:
    """The shipped list: completion, then growing."""
    return [{"name": "complete"}, {"name": "grow"}]


def build_refinements(entries) -> list[tuple[str, Any]]:
    """[(name, config)] from entries (dicts {name, **fields}, OmegaConf nodes or config
    dataclasses), in order; ValueError naming an unknown name or field, or a bad value."""
    out = []
    for i, e in enumerate(entries or []):
        if isinstance(e, tuple(REFINEMENTS.values())):
            name = next(k for k, v in REFINEMENTS.items() if isinstance(e, v))
            out.append((name, e))
            continue
        try:
            d = dict(e)
        except (TypeError, ValueError):
            raise ValueError(f"ModelingConfig.refine[{i}] must be a mapping with a 'name'; "
                             f"got {e!r}") from None
        name = d.pop("name", None)
        if name not in REFINEMENTS:
            raise ValueError(f"ModelingConfig.refine[{i}].name must be one of "
                             f"{list(REFINEMENTS)}; got {name!r}")
        cls = REFINEMENTS[name]
        known = {f.name for f in fields(cls)}
        bad = sorted(set(d) - known)
        if bad:
            raise ValueError(f"ModelingConfig.refine[{i}] ({name}): unknown field(s) {bad}; "
                             f"known: {sorted(known)}")
        out.append((name, cls(**d)))
    names = [n for n, _ in out]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ValueError(f"ModelingConfig.refine lists {dup} more than once")
    return out
