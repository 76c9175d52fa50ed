# Optimisation (schema simstairs.nn.train.OptimConfig)
epochs: 20
batch_size: 8
lr: 0.002
weight_decay: 0.0001
warmup_epochs: 1.0
loss: csce
csce_switch_epoch: 5
csce_lambda: 1.0
device: auto
threads: 2
val_every: 1
class_weighting: sqrt_inverse
small_tread_boost: 1.0
small_tread_points: 200
focal_gamma: 0.0
