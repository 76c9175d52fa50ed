# simstairs train: PointNet++ tread segmentation (schema: simstairs.nn.train.TrainConfig)
defaults:
  - model: tread
  - train: default
  - augment: paper
  - _self_

data:
  sources:
    - {path: dataset, weight: 1.0, max_samples: 0}
  val_fraction: 0.1
  samples_per_epoch: 512
  min_tread_points: 0
  tread_labels: step
out: runs/train
seed: 0
resume: true
init: ""
progress: true
