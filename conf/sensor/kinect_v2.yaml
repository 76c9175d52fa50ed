# kinect_v2: sensor preset fitted by `simstairs calibrate` to a real capture
# (0001_depth.png). Schema: simstairs/sensor/camera.py (CameraConfig), noise.py (NoiseConfig).
# The camera is time-of-flight, not stereo: the disparity-domain noise model is an
# approximation. baseline_m is a NOMINAL value that only sets the scale f*B of the
# model (f*B = 36.53 px*m): sigma_d is the depth noise expressed as a disparity,
# sigma_z = z^2 * sigma_d / (f*B), i.e. a noise growing with z^2 fitted over the
# capture's ranges; undulation_px is the low-frequency, spatially correlated part
# (ToF multipath / wiggling and surface unevenness), dropout_fraction the holes inside
# surfaces (low-reflectance and edge-invalidated pixels), flying_pixels_prob the mixed
# pixels the driver leaves at depth jumps. Stereo-only artefacts are off:
# stereo_shadow, left_band, the disparity search limit and subpixel quantisation.
# fitted: sigma_d=0.04098, undulation_px=0.5307, dropout_fraction=0.01978, dropout_blob_scale_px=3.788
# fit loss 4.064 (base preset d455 noise) -> 0.521 on 4 simulated views of a matched scene;
# log-ratio RMS sim vs real, before: plane_noise_m 0.98, local_noise_m 1.30, invalid_fraction_by_range 1.09; after: plane_noise_m 0.43, local_noise_m 0.66, invalid_fraction_by_range 0.64;
# pixel noise (mm) at 0.9/1.4/2.2 m: real 1.2/1.5/6.2, d455 2.9/7.0/17.5, calibrated 1.0/2.3/5.6;
# plane noise (mm) at 0.9/1.4/2.2 m: real 5.6/22.7/39.2, d455 3.1/9.1/16.5, calibrated 8.1/24.7/51.7;
# invalid pixels: real 0.114, d455 0.184, calibrated 0.102.
# Capture: Kinect v2 (ToF), one indoor frame of a carpeted 5-step stair seen from the floor
# (Shiaoming/stair-perception 0001), ranges 0.5-3.5 m. Caveats: the real pixel noise is
# nearly flat (~1.3 mm) below 1.3 m and the z^2 law is a compromise over the ranges;
# undulation_px also absorbs the real treads' unevenness (carpet, nosing strips) and ToF
# multipath, so it is an upper bound for the sensor alone; dropout_fraction /
# dropout_blob_scale_px stand in for the driver's edge invalidation (thin invalid lines along
# silhouettes) and the sparse far returns, which the blob model does not reproduce in shape.
# flying_pixels_prob is the d455 value (not fitted: weakly determined by one frame).
camera:
  name: kinect_v2
  width: 512
  height: 424
  hfov_deg: 70.0451
  vfov_deg: 60.257
  baseline_m: 0.1           # nominal (ToF)
  min_range_m: 0.5
  max_range_m: 4.5
noise:
  enabled: true
  sigma_d_px_range: [0.0409805, 0.0409805]
  undulation_px: 0.53067
  undulation_scale_px: 40.0
  subpixel_px: 0.0
  depth_unit_m: 0.001
  min_range_m: 0.5
  max_range_m: 4.5
  max_disparity_px: .inf
  stereo_shadow: false
  left_band: false
  flying_pixels_prob: 0.3
  flying_pixel_jump_m: 0.1
  dropout_fraction: 0.0197786
  dropout_blob_scale_px: 3.78776
  # OmegaConf merges dicts key by key: set a material to 0.0 to switch it off.
  material_dropout: {concrete: 0.0, wood: 0.0, carpet: 0.0, tile: 0.0, painted: 0.0, metal: 0.0, stone: 0.0, plaster: 0.0}
  material_blob_scale_px: 6.0
  model: stereo
  tof_sigma_m: 0.0
  tof_sigma_frac: 0.0
  multipath_m: 0.0
  multipath_materials: []
