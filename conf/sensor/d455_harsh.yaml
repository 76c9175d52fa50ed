# D455 at 848x480 in harsh conditions (sunlight, worn unit): more disparity noise and
# undulation, large wash-out blobs, more mixed pixels and specular loss.
# Mirrors simstairs.sensor.config.sensor_preset("d455_harsh").
camera:
  name: d455
  width: 848
  height: 480
  hfov_deg: 87.0
  vfov_deg: 56.48
  baseline_m: 0.095
  min_range_m: 0.4
  max_range_m: 6.0
noise:
  enabled: true
  sigma_d_px_range: [0.15, 0.4]
  undulation_px: 0.15
  undulation_scale_px: 60.0
  subpixel_px: 0.03125
  depth_unit_m: 0.001
  min_range_m: 0.4
  max_range_m: 6.0
  max_disparity_px: 126.0
  stereo_shadow: true
  left_band: true
  flying_pixels_prob: 0.6
  flying_pixel_jump_m: 0.1
  dropout_fraction: 0.12
  dropout_blob_scale_px: 30.0
  material_dropout: {concrete: 0.0, wood: 0.0, carpet: 0.0, tile: 0.15, painted: 0.08,
                     metal: 0.5, stone: 0.0, plaster: 0.03}
  material_blob_scale_px: 8.0
  model: stereo
  tof_sigma_m: 0.0
  tof_sigma_frac: 0.0
  multipath_m: 0.0
  multipath_materials: []
