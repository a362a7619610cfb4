sigma_t_m: 0.01
sigma_r_deg: 0.5
camera_rate_hz: 20
seed: 7
init_bias_from_gt: true
backend:
  num_recent_frames: 3
  use_imu: true
