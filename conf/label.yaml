# simstairs label: segmenter + modeling on a real capture -> labeled TXT/PLY + PNG + JSON with
# per-tread confidence (schema: simstairs.apps.label.LabelConfig)
defaults:
  - baseline: default
  - _self_

input: ""
index: 0
segmenter: baseline
checkpoint: ""
up: []
out: labeled
name: ""
review_below: 0.6
max_points: 10000
seed: 0
