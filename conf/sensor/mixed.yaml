# A camera drawn per frame (simstairs.sensor.config.draw_sensor): a preset by weight, then its
# focal length, mounting pitch / roll and noise levels jittered (mix:). camera / noise are unused
# while mix.presets is not empty.
# Mirrors simstairs.sensor.config.sensor_preset('mixed'); schema: simstairs/sensor/camera.py,
# noise.py, config.py.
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
  sigma_d_px_range:
  - 0.05
  - 0.25
  undulation_px: 0.05
  undulation_scale_px: 40.0
  subpixel_px: 0.03125
  depth_unit_m: 0.001
  min_range_m: 0.4
  max_range_m: 6.0
  max_disparity_px: 126.0
  stereo_shadow: true
  left_band: true
  flying_pixels_prob: 0.3
  flying_pixel_jump_m: 0.1
  dropout_fraction: 0.03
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
mix:
  presets:
    d455: 0.3
    d435: 0.2
    kinect_v1: 0.2
    kinect_v2_tof: 0.15
    l515: 0.15
  focal_jitter_frac: 0.03
  pitch_jitter_deg: 3.0
  roll_jitter_deg: 2.0
  noise_jitter_frac: 0.3
