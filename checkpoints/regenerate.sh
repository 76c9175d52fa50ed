#!/usr/bin/env bash
# Regenerates checkpoints/pointnet2_small.pt (about 25-30 min on 2 CPU cores):
# 2000 default-stairs d455 clouds, then 20 epochs x 480 clouds of the lite PointNet++ with
# the paper's augmentations and CSCE, then the last checkpoint without its optimizer state.
set -euo pipefail
cd "$(dirname "$0")/.."
simstairs generate n=2000 out=runs/data/train_d455 workers=2 shard_size=50 keep_depth=false seed=100
simstairs train 'data.sources=[{path:runs/data/train_d455,weight:1.0}]' data.val_fraction=0.05 \
  data.samples_per_epoch=480 train.epochs=20 train.val_every=4 train.csce_switch_epoch=6 out=runs/ship
python - <<'PY'
from simstairs.nn.pointnet2 import load_checkpoint, save_checkpoint
model, cfg, extra = load_checkpoint("runs/ship/last.pt")
extra.pop("optimizer", None)
save_checkpoint("checkpoints/pointnet2_small.pt", model, cfg, extra)
PY
