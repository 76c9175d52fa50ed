# Old, outdoor or hand-built stairs: rise and going vary from step to step (+-2 cm, +-3 cm
# about the flight's own), treads slope up to 3 deg, concrete and stone; any kind (add a
# kind_weights override); most nosings worn round (radius 0.5-2.5 cm, as boxes that step
# down a quarter circle).
rise_m: [0.12, 0.22]
going_m: [0.22, 0.40]
rise_jitter_m: 0.02
going_jitter_m: 0.03
tread_slope_deg: 3.0
worn_nosing_prob: 0.7
nosing_wear_m: [0.005, 0.025]
open_riser_prob: 0.1
kind_weights: {straight: 0.7, straight_landing: 0.15, l_turn: 0.15}
tread_materials: [concrete, stone, wood]
