# Learning-free stair-tread segmenter (normals -> horizontal planes -> height clusters ->
# ordering from the robot). Mirrors simstairs.baselines.BaselineConfig, the schema and single
# source of defaults; every field is documented in simstairs/baselines/config.py.

# points and normals
voxel_size_m: 0.0            # 0 = no down-sampling (a 10k-point frame is already sparse)
normal_knn: 10
normal_radius_m: 0.1
normal_backend: auto         # auto | open3d | scipy
# up axis, only when the caller gives none (camera optical frame)
up_prior_deg: 75.0
up_support_deg: 10.0
up_candidates: 200
# tread candidates and planes
plane_method: height         # height (1-D height histogram) | ransac (iterative Open3D segment_plane)
max_normal_tilt_deg: 25.0
height_bin_m: 0.005
height_tol_m: 0.03
min_peak_sep_m: 0.04
dist_m: 0.015
ransac_iters: 100
max_planes: 15
min_plane_points: 30
max_plane_tilt_deg: 10.0
# assigning points to a plane
assign_sigma: 2.5
assign_min_m: 0.006
assign_max_frac: 0.45
assign_max_tilt_deg: 60.0
footprint_cell_m: 0.05
component_cell_rad: 0.03
component_cell_m: 0.1
# which planes are steps, and their order
under_camera_m: 0.25
border_margin_deg: 2.0
min_elongation: 1.5
axis_agree_deg: 30.0
max_wall_top_m: 0.2
order_tol_m: 0.1
rise_frac_tol: 0.3
complete_steps: true         # look for missed steps where the staircase found so far predicts them
