"""Learning-free baselines (docs/design.md §1: the "learning-free baseline" segmenter).

`segment_baseline(points, up=..., cfg=BaselineConfig(...))` labels stair treads from plane
geometry alone (normals -> horizontal planes -> height clustering -> ordering from the
robot), producing the per-point labels `simstairs.modeling.model_stairs` consumes.
Open3D is imported lazily by the functions that need it.
"""

from .config import BaselineConfig
from .segment import BaselineResult, Surface, segment_baseline, segment_baseline_result

__all__ = ["BaselineConfig", "BaselineResult", "Surface", "segment_baseline",
           "segment_baseline_result"]
