# simstairs predict: segment + model one cloud (schema: simstairs.apps.predict.PredictConfig)
defaults:
  - baseline: default
  - _self_

input: ""
index: 0
segmenter: baseline
up: []
use_sample_up: true
cam_height_m: 0.0
max_points: 10000
seed: 0
out: model.json
png: ""
checkpoint: ""
device: cpu
passes: 1          # pointnet2: passes on different point subsets, probabilities averaged
