vo:
  window_keyframes: 7
tracker:
  max_iterations: 20
backend:
  num_recent_frames: 4
  imu:
    gravity_w: [0, 0, -9.81]
vio:
  imu_prediction: true
  tracking_factor: true
  pose_feedback: relative
  max_imu_only_s: 1.0
  static_window_s: 1.0
