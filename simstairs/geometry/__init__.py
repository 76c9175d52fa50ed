"""Shared low-level geometry: building-code priors of stairs (`StairPriors`)."""

from .priors import PRIORS, StairPriors

__all__ = ["PRIORS", "StairPriors"]
