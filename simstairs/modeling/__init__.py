"""Stair modeling from labelled points (paper III.D, DESIGN §6): grouping, RANSAC planes,
measurement correction and step height/depth. numpy only (Open3D optional, imported lazily).
"""

from .config import ModelingConfig
from .model import StairModel, Tread, model_stairs

__all__ = ["ModelingConfig", "StairModel", "Tread", "model_stairs"]
