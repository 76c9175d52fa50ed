"""Shared low-level geometry: building-code priors of stairs (`StairPriors`), the optical
frame's up (`CAM_UP`), footprints (`footprint`)."""

from .priors import PRIORS, StairPriors
from .vec import CAM_UP

__all__ = ["CAM_UP", "PRIORS", "StairPriors"]
