# simstairs ablate, the `small` preset (schema: simstairs.apps.ablate.AblateConfig): the paper's
# Table I rows on 2 CPU cores in about an hour. Train and validation sets are residential stairs
# seen by the d455 model (different seeds); the generalization set is open-riser industrial
# stairs (steeper, metal sheets) with the harsher d455 noise: never used in training.
defaults:
  - model: tread
  - _self_

out: runs/ablate
seed: 0
workers: 2
train_set: {stairs: residential, sensor: d455, n: 600, seed: 0}
val_set: {stairs: residential, sensor: d455, n: 100, seed: 1}
gen_set: {stairs: industrial_open, sensor: d455_harsh, n: 100, seed: 2}
train:
  epochs: 8
  batch_size: 8
  lr: 0.002
  weight_decay: 0.0001
  warmup_epochs: 0.5
  loss: ce            # each row sets ce or csce
  csce_switch_epoch: 3
  csce_lambda: 1.0
  device: auto
  threads: 2
  val_every: 0
  class_weighting: sqrt_inverse
  small_tread_boost: 1.0
  small_tread_points: 200
samples_per_epoch: 400
rows: [Baseline, NoCor, CSCE, RRS, RRNS, RBS, RGP, RRPG, All]
augment:
  rrs: {prob: 0.5, sigma: 1.0}
  rrns: {prob: 0.3, riser_prob: 0.5}
  rbs: {prob: 0.5, radius_m: 0.15}
  rgp: {prob: 1.0, sigma_m: 0.003}
  rrpg: {prob: 0.5, coef: 0.6, sigma_rel: 0.5}
rotate_deg: 30.0
up_noise_deg: 1.0
progress: true
