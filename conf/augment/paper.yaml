# @package _global_
# The paper's five augmentations + a yaw about up (simstairs.nn.augment; resampling to the net's
# input size is done by the trainer).
augment:
  - {name: rrs, prob: 0.5, sigma: 1.0}
  - {name: rrns, prob: 0.3, riser_prob: 0.5}
  - {name: rbs, prob: 0.5, radius_m: 0.15}
  - {name: rrpg, prob: 0.5, coef: 0.6, sigma_rel: 0.5}
  - {name: rgp, prob: 1.0, sigma_m: 0.003, clip_m: 0.01}
  - {name: rotate_up, prob: 1.0, max_angle_deg: 30.0}
