# simstairs scene: one sampled staircase (schema: simstairs.config.SceneConfig)
defaults:
  - stairs: default
  - _self_

seed: 0
out: scene
mesh_formats: [ply]
render: true
render_width: 960
render_height: 640
