# simstairs realism: sim-to-real statistics of a real capture vs a simulated dataset
# (schema: simstairs.apps.realism.RealismConfig; statistics: simstairs.sim2real).
#
# The defaults are the Kinect v2 sample of ../shared/realdata/shiaoming-stair-perception/
# (run from the repository root): 0001_depth.png, 512x424 16-bit millimetres, intrinsics
# fitted from the published cloud (fx = fy = 365.3, cx = 254.7, cy = 208.6 px), IMU attitude
# from 0001_imu.txt (pitch 26.96 deg down, roll 0.12 deg; `attitude` is [roll, pitch]).
#   simstairs realism sim=DATASET out=realism-kinect
# Another depth image: real=FILE fx=.. fy=.. cx=.. cy=.. (width/height default to the
# image's) or camera=<conf/sensor preset>, and attitude=null / up=[x,y,z] / attitude=[r,p].
# A cloud (.pcd/.ply/.txt): real=FILE up=[x,y,z] attitude=null (intrinsics are ignored).
real: ../shared/realdata/shiaoming-stair-perception/0001_depth.png
real_index: 0
fx: 365.3
fy: 365.3
cx: 254.7
cy: 208.6
width: 512
height: 424
camera: ""
depth_scale_m: 0.001
up: null
attitude: [0.12, 26.96]
sim: dataset
sim_samples: 8
out: realism
seed: 0
plots: true
stats:                     # simstairs.sim2real.stats.StatsConfig (docstring: each field)
  range_bins_m: [0.4, 0.6, 0.8, 1.0, 1.25, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 5.0, 6.0]
  max_points: 40000
  normal_knn: 20
  normal_radius_m: 0.1
  plane_tilt_deg: 20.0
  assign_tilt_deg: 60.0
  refine_up: true
  height_bin_m: 0.005
  height_tol_m: 0.03
  min_peak_sep_m: 0.04
  min_plane_points: 200
  clip_sigma: 3.5
  min_incidence: 0.08
  min_bin_count: 50
  angle_bin_deg: 3.0
  density_cell_m: 0.1
  hole_close_px: 10
  edge_jump_m: 0.05
  edge_jump_rel: 0.03
  edge_noise_k: 6.0
