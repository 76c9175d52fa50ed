#!/usr/bin/env bash
# Regenerates checkpoints/pointnet2_small.pt (about 3.5 h on 2 CPU cores), in three stages:
# 1. 4000 default-stairs d455 clouds (seeds 100, 101), 24 epochs x 2400 clouds of the `tread`
#    PointNet++ (lite, tread vs non-step from xyz + estimated normals, step order from
#    heights), uniform input sampling, the paper's augmentations, CSCE from epoch 9;
# 2. 4000 more clouds (seeds 102, 103), then 30 epochs x 2400 clouds over all 8000 started from
#    stage 1's weights (init=), with range^2 input sampling (model.sampling=range: far treads
#    keep more of the 4096 points) and CSCE throughout;
# 3. 20 more epochs x 2400 clouds over the same 8000 from stage 2's weights, with per-point CE
#    weights on treads with few input points (train.small_tread_boost=4,
#    small_tread_points=300: the far, sparse treads the net missed most), lr 1e-3.
# The last checkpoint is shipped without its optimizer state; its log is
# checkpoints/pointnet2_small.log.csv (stage 3; stages 1 and 2: pointnet2_small_stage{1,2}.log.csv).
set -euo pipefail
cd "$(dirname "$0")/.."
for s in 100:train_d455 101:train_d455_b 102:train_d455_c 103:train_d455_d; do
  simstairs generate n=2000 out=runs/data/${s#*:} workers=2 shard_size=50 keep_depth=false seed=${s%%:*}
done
simstairs train model=tread model.sampling=random \
  'data.sources=[{path:runs/data/train_d455,weight:1.0},{path:runs/data/train_d455_b,weight:1.0}]' \
  data.val_fraction=0.02 data.samples_per_epoch=2400 train.epochs=24 train.val_every=6 \
  train.csce_switch_epoch=8 out=runs/ship2
simstairs train model=tread model.sampling=range init=runs/ship2/last.pt \
  'data.sources=[{path:runs/data/train_d455,weight:1.0},{path:runs/data/train_d455_b,weight:1.0},{path:runs/data/train_d455_c,weight:1.0},{path:runs/data/train_d455_d,weight:1.0}]' \
  data.val_fraction=0.02 data.samples_per_epoch=2400 train.epochs=30 train.val_every=5 \
  train.lr=1.5e-3 train.warmup_epochs=0.5 train.csce_switch_epoch=0 out=runs/ship3
simstairs train model=tread model.sampling=range init=runs/ship3/last.pt \
  'data.sources=[{path:runs/data/train_d455,weight:1.0},{path:runs/data/train_d455_b,weight:1.0},{path:runs/data/train_d455_c,weight:1.0},{path:runs/data/train_d455_d,weight:1.0}]' \
  data.val_fraction=0.02 data.samples_per_epoch=2400 train.epochs=20 train.val_every=5 \
  train.lr=1e-3 train.warmup_epochs=0.5 train.csce_switch_epoch=0 \
  train.small_tread_boost=4.0 train.small_tread_points=300 out=runs/ship4
python - <<'PY'
from simstairs.nn.pointnet2 import load_checkpoint, save_checkpoint
model, cfg, extra = load_checkpoint("runs/ship4/last.pt")
extra.pop("optimizer", None)
save_checkpoint("checkpoints/pointnet2_small.pt", model, cfg, extra)
PY
cp runs/ship2/log.csv checkpoints/pointnet2_small_stage1.log.csv
cp runs/ship3/log.csv checkpoints/pointnet2_small_stage2.log.csv
cp runs/ship4/log.csv checkpoints/pointnet2_small.log.csv
cp runs/ship4/curves.png docs/pointnet2_small_curves.png
