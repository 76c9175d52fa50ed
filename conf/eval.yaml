# simstairs eval: segmenter + modeling over labeled datasets (schema: simstairs.eval.evaluate.EvalConfig)
defaults:
  - baseline: default
  - _self_

dataset: [dataset]
segmenter: oracle
settings: [imu, cloud_only]  # imu: the sample's up (+ IMU error) and camera height; cloud_only: the cloud alone
up_noise_deg: 1.0          # IMU attitude error (deg, per axis) on that up; 0 = exact
use_sample_height: true    # imu: also the camera height above the stand surface (leg kinematics)
height_noise_m: 0.01       # its error (std, m)
max_samples: 0
min_visible_points: 30
group_by: [approach]
seed: 0
repeats: 1                 # seeds seed .. seed+repeats-1, pooled, one row per seed
passes: 1                  # pointnet2: passes on different point subsets, probabilities averaged
out: eval
progress: true
checkpoint: ""
device: cpu
