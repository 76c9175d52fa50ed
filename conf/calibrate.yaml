# simstairs calibrate: fit the depth-noise model to a real capture and write a sensor preset
# (schema: simstairs.calibrate.CalibrateConfig; method: simstairs/calibrate.py).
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
