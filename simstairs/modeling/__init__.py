"""Stair modeling from labelled points (paper III.D, design §6): grouping, RANSAC planes,
measurement correction, the global staircase fit and step height/depth. numpy only (Open3D
optional, imported lazily).
"""

from .config import ModelingConfig
from .lattice import LatticeFit, fit_lattice
from .model import StairModel, Tread, model_stairs

__all__ = ["LatticeFit", "ModelingConfig", "StairModel", "Tread", "fit_lattice", "model_stairs"]
