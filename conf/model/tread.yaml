# The shipped recipe: lite PointNet++ that labels tread vs non-step (num_steps 1) from xyz +
# estimated normals, input points drawn with weights range^2 (far treads keep more); the
# step order is read off the tread heights (order: height, see
# simstairs.ordering). Learns far faster on 2 CPU cores than the paper's 17-way
# order labels (README, "Training"). Schema simstairs.nn.pointnet2.PointNet2Config
num_steps: 1
width: lite
npoints: [1024, 256, 64, 16]
radii: [0.1, 0.2, 0.4, 0.8]
nsample: 32
use_normals: true
dropout: 0.0
input_points: 4096
align_up: true
sampling: range
order: height
