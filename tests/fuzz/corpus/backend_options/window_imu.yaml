# backend window options (backend/options_yaml.h)
num_recent_frames: 4
use_imu: true
batch: false
max_iterations: 8
step_tolerance: 1.0e-6
relative_pose_huber: 0
prior_rotation_sigma_rad: 0.01
T_b_c: [-0.0216401454975, -0.064676986768, 0.00981073058949, -0.0077, 0.0105, 0.7018, 0.7123]
relative_pose: {information_scale: 0.005, min_eigenvalue: 1e-9}
imu:
  gravity_w: [0, 0, -9.81]
  scheme: midpoint
