# PointNet++ SSG, half channels (~0.24M parameters, ~3x faster on CPU); schema simstairs.nn.pointnet2.PointNet2Config
num_steps: 16
width: lite
npoints: [1024, 256, 64, 16]
radii: [0.1, 0.2, 0.4, 0.8]
nsample: 32
use_normals: false
dropout: 0.0
input_points: 4096
align_up: true
sampling: random
order: net
