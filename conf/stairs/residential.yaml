# Residential stairs, building-code-like (e.g. rise <= ~0.19-0.20 m, going >= ~0.25 m),
# closed risers, narrow, often walled, wood/carpet treads.
num_steps: [3, 15]
rise_m: [0.15, 0.20]
going_m: [0.24, 0.30]
width_m: [0.8, 1.2]
nosing_m: [0.015, 0.035]
tread_thickness_m: [0.025, 0.045]
open_riser_prob: 0.05
metal_sheet_prob: 0.0
kind_weights: {straight: 0.6, straight_landing: 0.1, l_turn: 0.3}
top_landing_depth_m: [0.8, 1.4]
side_wall_weights: {none: 0.1, left: 0.25, right: 0.25, both: 0.4}
handrail_weights: {none: 0.3, left: 0.3, right: 0.3, both: 0.1}
tread_materials: [wood, carpet, tile, painted]
