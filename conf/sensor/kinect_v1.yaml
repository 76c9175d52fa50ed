# Microsoft Kinect v1 (structured light): 640x480 depth, 57 x 43 deg, 75 mm projector-camera
# baseline, 0.8-4.0 m; disparity in 1/8 px steps with sigma_d 0.04-0.08 px (Nguyen et al. 2012's
# sigma_z to within 10 % over 1.5-4 m); projector shadow, no edge band.
# Mirrors simstairs.sensor.config.sensor_preset('kinect_v1'); schema: simstairs/sensor/camera.py,
# noise.py, config.py.
camera:
  name: kinect_v1
  width: 640
  height: 480
  hfov_deg: 57.0
  vfov_deg: 44.31
  baseline_m: 0.075
  min_range_m: 0.8
  max_range_m: 4.0
noise:
  enabled: true
  sigma_d_px_range:
  - 0.04
  - 0.08
  undulation_px: 0.03
  undulation_scale_px: 40.0
  subpixel_px: 0.125
  depth_unit_m: 0.001
  min_range_m: 0.8
  max_range_m: 4.0
  max_disparity_px: .inf
  stereo_shadow: true
  left_band: false
  flying_pixels_prob: 0.3
  flying_pixel_jump_m: 0.1
  dropout_fraction: 0.02
  dropout_blob_scale_px: 12.0
  material_dropout:
    concrete: 0.0
    wood: 0.0
    carpet: 0.0
    tile: 0.05
    painted: 0.02
    metal: 0.3
    stone: 0.0
    plaster: 0.0
  material_blob_scale_px: 6.0
  model: stereo
  tof_sigma_m: 0.0
  tof_sigma_frac: 0.0
  multipath_m: 0.0
  multipath_materials: []
