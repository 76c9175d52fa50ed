# simstairs calibrate: fit the depth-noise model to a real capture and write a sensor preset
# (schema: simstairs.sim2real.calibrate.CalibrateConfig; method: simstairs/sim2real/calibrate.py).
#
# Defaults: the Kinect v2 sample (see conf/realism.yaml for the capture fields), a
# time-of-flight camera, written to out/kinect_v2.yaml; conf/sensor/kinect_v2.yaml is that
# file. Run from the repository root:
#   simstairs calibrate out=calib-kinect            (then: cp calib-kinect/kinect_v2.yaml conf/sensor/)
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
out: calibration
name: kinect_v2
base_sensor: d455          # its noise is the report's "before" and the unfitted fields' source
baseline_m: 0.1            # nominal for ToF: only sets the f*B scale of sigma_d
min_range_m: null          # null: the capture's valid depth range
max_range_m: null
tof: true
fit: [sigma_d, undulation_px, dropout_fraction, dropout_blob_scale_px]   # also: flying_pixels_prob
scene: match               # match: viewpoint + stair estimated from the capture; random
n_views: 4
seed: 0
max_evals: 80
backend: mujoco
plots: true
notes: |
  Capture: Kinect v2 (ToF), one indoor frame of a carpeted 5-step stair seen from the floor
  (Shiaoming/stair-perception 0001), ranges 0.5-3.5 m. Caveats: the real pixel noise is
  nearly flat (~1.3 mm) below 1.3 m and the z^2 law is a compromise over the ranges;
  undulation_px also absorbs the real treads' unevenness (carpet, nosing strips) and ToF
  multipath, so it is an upper bound for the sensor alone; dropout_fraction /
  dropout_blob_scale_px stand in for the driver's edge invalidation (thin invalid lines along
  silhouettes) and the sparse far returns, which the blob model does not reproduce in shape.
  flying_pixels_prob is the d455 value (not fitted: weakly determined by one frame).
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
