# Industrial / service stairs: steep, open risers on stringers, metal-sheet or slab treads.
num_steps: [3, 15]
rise_m: [0.18, 0.22]
going_m: [0.20, 0.27]
width_m: [0.6, 1.0]
nosing_m: [0.0, 0.02]
tread_thickness_m: [0.03, 0.05]
open_riser_prob: 1.0
metal_sheet_prob: 0.7
stringer_prob: 1.0
kind_weights: {straight: 0.7, straight_landing: 0.1, l_turn: 0.2}
top_landing_depth_m: [0.8, 1.2]
side_wall_weights: {none: 0.6, left: 0.15, right: 0.15, both: 0.1}
handrail_weights: {none: 0.0, left: 0.1, right: 0.1, both: 0.8}
tread_materials: [concrete, painted]
