# A perfect depth sensor with the D455 848x480 geometry: the output is the rendered depth,
# unchanged wherever there is a surface (no noise, quantisation, range limits or holes).
# Mirrors simstairs.sensor.config.sensor_preset("clean").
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
  enabled: false
  sigma_d_px_range: [0.0, 0.0]
  undulation_px: 0.0
  undulation_scale_px: 40.0
  subpixel_px: 0.0
  depth_unit_m: 0.0
  min_range_m: 0.0
  max_range_m: .inf
  max_disparity_px: .inf
  stereo_shadow: false
  left_band: false
  flying_pixels_prob: 0.0
  flying_pixel_jump_m: 0.1
  dropout_fraction: 0.0
  dropout_blob_scale_px: 12.0
  material_dropout: {concrete: 0.0, wood: 0.0, carpet: 0.0, tile: 0.0, painted: 0.0,
                     metal: 0.0, stone: 0.0, plaster: 0.0}
  material_blob_scale_px: 6.0
  model: stereo
  tof_sigma_m: 0.0
  tof_sigma_frac: 0.0
  multipath_m: 0.0
  multipath_materials: []
