# An L515-like LiDAR camera (MEMS-scanned time of flight): 1024x768, 70 x 55 deg, 0.25-9 m; per-pixel
# depth noise 1 mm + 0.15 % of the range, few flying pixels, multipath on shiny surfaces.
# Mirrors simstairs.sensor.config.sensor_preset('l515'); schema: simstairs/sensor/camera.py,
# noise.py, config.py.
camera:
  name: l515
  width: 1024
  height: 768
  hfov_deg: 70.0
  vfov_deg: 55.41
  baseline_m: 0.1
  min_range_m: 0.25
  max_range_m: 9.0
noise:
  enabled: true
  sigma_d_px_range:
  - 0.0
  - 0.0
  undulation_px: 0.0
  undulation_scale_px: 40.0
  subpixel_px: 0.0
  depth_unit_m: 0.001
  min_range_m: 0.25
  max_range_m: 9.0
  max_disparity_px: .inf
  stereo_shadow: false
  left_band: false
  flying_pixels_prob: 0.15
  flying_pixel_jump_m: 0.1
  dropout_fraction: 0.03
  dropout_blob_scale_px: 12.0
  material_dropout:
    concrete: 0.0
    wood: 0.0
    carpet: 0.0
    tile: 0.05
    painted: 0.02
    metal: 0.15
    stone: 0.0
    plaster: 0.0
  material_blob_scale_px: 6.0
  model: tof
  tof_sigma_m: 0.001
  tof_sigma_frac: 0.0015
  multipath_m: 0.02
  multipath_materials:
  - metal
  - tile
