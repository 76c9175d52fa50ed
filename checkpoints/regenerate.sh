#!/usr/bin/env bash
# Regenerates checkpoints/pointnet2_small.pt (about 80 min on 2 CPU cores):
# 4000 default-stairs d455 clouds (two seeds), then 24 epochs x 2400 clouds of the `tread`
# PointNet++ (lite, tread vs non-step from xyz + estimated normals, step order from heights)
# with the paper's augmentations and CSCE from epoch 9, then the last checkpoint without its
# optimizer state. The shipped file's log is checkpoints/pointnet2_small.log.csv.
set -euo pipefail
cd "$(dirname "$0")/.."
simstairs generate n=2000 out=runs/data/train_d455 workers=2 shard_size=50 keep_depth=false seed=100
simstairs generate n=2000 out=runs/data/train_d455_b workers=2 shard_size=50 keep_depth=false seed=101
simstairs train model=tread \
  'data.sources=[{path:runs/data/train_d455,weight:1.0},{path:runs/data/train_d455_b,weight:1.0}]' \
  data.val_fraction=0.02 data.samples_per_epoch=2400 train.epochs=24 train.val_every=6 \
  train.csce_switch_epoch=8 out=runs/ship2
python - <<'PY'
from simstairs.nn.pointnet2 import load_checkpoint, save_checkpoint
model, cfg, extra = load_checkpoint("runs/ship2/last.pt")
extra.pop("optimizer", None)
save_checkpoint("checkpoints/pointnet2_small.pt", model, cfg, extra)
PY
cp runs/ship2/log.csv checkpoints/pointnet2_small.log.csv
cp runs/ship2/curves.png docs/pointnet2_small_curves.png
