# Learning-free stair-tread segmenter (normals -> horizontal planes -> height clusters ->
# ordering from the robot). Mirrors simstairs.baselines.BaselineConfig, the schema and single
# source of defaults; every field is documented in simstairs/baselines/config.py.

# points and normals
voxel_size_m: 0.0            # 0 = no down-sampling (a 10k-point frame is already sparse)
normal_knn: 10
normal_radius_m: 0.1
normal_backend: auto         # auto | open3d | scipy
# tread candidates and planes
plane_method: height         # height (1-D height histogram) | ransac (iterative Open3D segment_plane)
height_bin_m: 0.005
height_tol_m: 0.03
min_peak_sep_m: 0.04
dist_m: 0.015
ransac_iters: 100
min_plane_points: 30
# which planes are steps, and their order (the other numbers: module constants in
# simstairs/baselines/config.py)
complete_steps: true         # look for missed steps where the staircase found so far predicts them
