# simstairs regress: the known-geometry regression suite (schema: simstairs.eval.regress.RegressConfig).
# Every combination of sensors x open_risers x rises_m x goings_m x views is one case (fixed seeds),
# modeled from oracle labels and compared with the analytic truth. Tolerances: per case, and
# targets on the mean over the cases whose first visible tread is within max_range_m.
seed: 0
num_steps: 6
width_m: 1.2
nosing_m: 0.02
top_landing_depth_m: 1.2
open_risers:
- false
- true
rises_m:
- 0.12
- 0.17
- 0.21
goings_m:
- 0.25
- 0.3
- 0.35
views:
- name: front
  approach: ascending
  height_m: 1.0
  pitch_deg: 20.0
  yaw_deg: 0.0
  roll_deg: 0.0
  distance_m: 1.0
- name: pitched45
  approach: ascending
  height_m: 1.2
  pitch_deg: 45.0
  yaw_deg: 0.0
  roll_deg: 0.0
  distance_m: 0.6
- name: yawed30
  approach: ascending
  height_m: 1.0
  pitch_deg: 30.0
  yaw_deg: 30.0
  roll_deg: 3.0
  distance_m: 1.0
- name: descending
  approach: descending
  height_m: 1.0
  pitch_deg: 40.0
  yaw_deg: 0.0
  roll_deg: 0.0
  distance_m: 0.4
sensors:
- clean
- d455
tolerances:
  clean:
    case_HE_m: 0.005
    case_DE_m: 0.01
    mean_HE_m: 0.002
    mean_DE_m: 0.003
    min_NE: 0.9999
  d455:
    case_HE_m: 0.015
    case_DE_m: 0.03
    mean_HE_m: 0.006
    mean_DE_m: 0.012
    min_NE: 0.995
max_range_m: 3.0
n_points: 10000
backend: mujoco
min_visible_points: 30
ablation_views:
- pitched45
- yawed30
out: regress
# The failure-mode suite (schema: simstairs.eval.failures.FailureConfig): the exact labels
# corrupted as segmenters fail, over views drawn across the generator's ranges, two cameras,
# clean and d455 noise, imu and cloud_only. The gated kinds' rows of the gated sensors decide
# the exit code; the others are reported until they meet their targets.
failures:
  enabled: true
  seed: 0
  views_per_camera: 10
  gate: [drop_one, merge, floor_strip]
  gate_sensors: [clean]
