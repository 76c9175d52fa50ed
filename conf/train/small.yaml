# A short run for 2 CPU cores (schema simstairs.nn.train.OptimConfig)
epochs: 8
batch_size: 8
lr: 0.002
weight_decay: 0.0001
warmup_epochs: 0.5
loss: csce
csce_switch_epoch: 3
csce_lambda: 1.0
device: auto
threads: 2
val_every: 2
class_weighting: sqrt_inverse
small_tread_boost: 1.0
small_tread_points: 200
focal_gamma: 0.0
