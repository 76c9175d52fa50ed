"""Step order from geometry: which horizontal surfaces are steps, and their numbers from
the robot (a segmentation stage; numpy and scipy only).

Every segmenter ends here, by what it gives:

* a plane-based segmenter (the learning-free baseline) gives every horizontal surface it
  found, floors, landings and box tops included: `split_components` then
  `order_surfaces` (`surfaces`) give each surface a role (stand surface, step, landing,
  rejected) and a number;
* a per-point classifier (PointNet++ with `model.order=height`, the `oracle_height`
  segmenter) gives the points it calls tread: `order_by_height` (`heights`) splits them
  into height levels and numbers them.

Both number the steps by whole rises from a reference level with one rise estimator,
`rise.rise_on_grid`, so a missed tread or a mid landing uses up a number, as the truth
labels do. They take different inputs, not different ideas: each run on the other's input
(the baseline's surfaces as a tread mask; the net's tread levels as surfaces, without the
floors the net does not call tread) measured far worse on validation (docs/decisions.md).
"""

from .heights import height_levels, order_by_height, stand_height
from .rise import rise_on_grid, step_numbers
from .surfaces import SurfaceDesc, image_down, order_surfaces, split_components

__all__ = ["SurfaceDesc", "height_levels", "image_down", "order_by_height", "order_surfaces",
           "rise_on_grid", "split_components", "stand_height", "step_numbers"]
