# simstairs generate: labeled synthetic clouds (schema: simstairs.dataset.generate.GenerateConfig)
defaults:
  - stairs: default
  - sensor: d455
  - _self_

n: 64
out: dataset
seed: 0
workers: 1
executor: local
ray_address: ""
shard_size: 16
n_points: 10000
backend: mujoco
views_per_scene: 1
max_scene_tries: 5
keep_depth: true
progress: true
