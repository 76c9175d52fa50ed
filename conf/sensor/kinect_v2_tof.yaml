# Microsoft Kinect v2 as time of flight: 512x424, 70.6 x 60 deg, 0.5-4.5 m; per-pixel depth noise
# 0.2 mm + 0.18 % of the range, strong flying pixels at depth jumps, multipath excess range up to
# 3 cm on shiny surfaces (metal, tile). kinect_v2.yaml is instead a fit of the stereo model to one
# real frame.
# Mirrors simstairs.sensor.config.sensor_preset('kinect_v2_tof'); schema: simstairs/sensor/camera.py,
# noise.py, config.py.
camera:
  name: kinect_v2
  width: 512
  height: 424
  hfov_deg: 70.6
  vfov_deg: 60.77
  baseline_m: 0.1
  min_range_m: 0.5
  max_range_m: 4.5
noise:
  enabled: true
  sigma_d_px_range:
  - 0.0
  - 0.0
  undulation_px: 0.02
  undulation_scale_px: 40.0
  subpixel_px: 0.0
  depth_unit_m: 0.001
  min_range_m: 0.5
  max_range_m: 4.5
  max_disparity_px: .inf
  stereo_shadow: false
  left_band: false
  flying_pixels_prob: 0.6
  flying_pixel_jump_m: 0.1
  dropout_fraction: 0.02
  dropout_blob_scale_px: 12.0
  material_dropout:
    concrete: 0.0
    wood: 0.0
    carpet: 0.0
    tile: 0.05
    painted: 0.02
    metal: 0.2
    stone: 0.0
    plaster: 0.0
  material_blob_scale_px: 6.0
  model: tof
  tof_sigma_m: 0.0002
  tof_sigma_frac: 0.0018
  multipath_m: 0.03
  multipath_materials:
  - metal
  - tile
