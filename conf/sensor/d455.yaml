# Intel RealSense D455 depth stream at 848x480 (fx = fy = 447 px, baseline 95 mm), with the
# D4xx noise model at typical indoor quality. Mirrors simstairs.sensor.config.sensor_preset("d455");
# schema and field meanings: simstairs/sensor/camera.py (CameraConfig), noise.py (NoiseConfig).
camera:
  name: d455
  width: 848
  height: 480
  hfov_deg: 87.0
  vfov_deg: 56.48        # square pixels (datasheet nominal 58 +-3)
  baseline_m: 0.095
  min_range_m: 0.4
  max_range_m: 6.0
noise:
  enabled: true
  sigma_d_px_range: [0.05, 0.25]   # per-frame U(lo, hi), disparity px
  undulation_px: 0.05
  undulation_scale_px: 40.0
  subpixel_px: 0.03125             # 1/32 px
  depth_unit_m: 0.001              # Z16, 1 mm
  min_range_m: 0.4
  max_range_m: 6.0
  max_disparity_px: 126.0
  stereo_shadow: true
  left_band: true
  flying_pixels_prob: 0.3
  flying_pixel_jump_m: 0.1
  dropout_fraction: 0.03
  dropout_blob_scale_px: 12.0
  # OmegaConf merges dicts key by key: set a material to 0.0 to switch it off.
  material_dropout: {concrete: 0.0, wood: 0.0, carpet: 0.0, tile: 0.05, painted: 0.02,
                     metal: 0.3, stone: 0.0, plaster: 0.0}
  material_blob_scale_px: 6.0
  model: stereo
  tof_sigma_m: 0.0
  tof_sigma_frac: 0.0
  multipath_m: 0.0
  multipath_materials: []
