# Public buildings: low comfortable rises, deep goings, wide, handrails both sides,
# landings on long runs, stone/concrete/tile treads.
num_steps: [3, 15]
rise_m: [0.13, 0.175]
going_m: [0.28, 0.35]
width_m: [1.2, 3.0]
nosing_m: [0.0, 0.03]
tread_thickness_m: [0.04, 0.08]
open_riser_prob: 0.0
kind_weights: {straight: 0.5, straight_landing: 0.3, l_turn: 0.2}
top_landing_depth_m: [1.2, 2.0]
mid_landing_depth_m: [1.2, 1.6]
side_wall_weights: {none: 0.3, left: 0.1, right: 0.1, both: 0.5}
handrail_weights: {none: 0.0, left: 0.0, right: 0.0, both: 1.0}
tread_materials: [stone, concrete, tile]
