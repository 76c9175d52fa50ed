"""What a staircase can be: one set of building-code ranges for every stage.

The learning-free baseline, the step ordering and the modeling all ask the same questions
(is this gap a rise? is this surface too deep for a tread?); they read the answers here, so
one idea has one value.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class StairPriors:
    """Ranges of real stairs, metres.

    rise_m: (lo, hi) rise per step. Building codes give about 0.10-0.22 m; the range is a
      little wider so that a worn or odd stair is not refused, and no wider, because a
      spacing below it would let the global fit read every other tread as missed.
    going_m: (lo, hi) going (nosing to nosing) per step; codes give about 0.22-0.40 m.
    tread_depth_max_m: a flat surface deeper than this (along the flight) is a floor or a
      landing, not a tread (the largest going plus a nosing, with margin).
    landing_depth_m: (lo, hi) depth of a landing along the flight.
    """

    rise_m: tuple[float, float] = (0.08, 0.25)
    going_m: tuple[float, float] = (0.15, 0.50)
    tread_depth_max_m: float = 0.6
    landing_depth_m: tuple[float, float] = (0.6, 3.0)

    def __post_init__(self) -> None:
        for name in ("rise_m", "going_m", "landing_depth_m"):
            lo, hi = getattr(self, name)
            if not (0 < lo < hi):
                raise ValueError(f"StairPriors.{name} must be (lo, hi) with 0 < lo < hi; "
                                 f"got {getattr(self, name)!r}")
        if not self.tread_depth_max_m > 0:
            raise ValueError(f"StairPriors.tread_depth_max_m must be > 0; got "
                             f"{self.tread_depth_max_m!r}")


PRIORS = StairPriors()
