# Default ranges (schema: simstairs.procgen.spec.StairRanges; these equal its dataclass defaults)
num_steps: [2, 15]
rise_m: [0.10, 0.22]
going_m: [0.20, 0.40]
width_m: [0.6, 3.0]
nosing_m: [0.0, 0.04]
tread_thickness_m: [0.03, 0.08]
rise_jitter_m: 0.005
going_jitter_m: 0.010
tread_slope_deg: 1.0
open_riser_prob: 0.25
metal_sheet_prob: 0.4
kind_weights: {straight: 0.6, straight_landing: 0.2, l_turn: 0.2}
top_landing_depth_m: [0.8, 2.0]
mid_landing_depth_m: [0.8, 1.6]
side_wall_weights: {none: 0.3, left: 0.2, right: 0.2, both: 0.3}
stringer_prob: 0.5
handrail_weights: {none: 0.4, left: 0.2, right: 0.2, both: 0.2}
clutter_prob: 0.5
clutter_max_boxes: 4
tread_materials: [wood, concrete, carpet, tile, stone, painted]
yaw_deg: [-180.0, 180.0]
offset_m: [-1.0, 1.0]
