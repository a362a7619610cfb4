# dvio synth options
start_s: 5
duration_s: 2
seed: 1
noise: true
camera_rate_hz: 20
exposure_variation: 0.1
scene_kind: room
camera:
  model: euroc
  downscale: 2
imu:
  rate_hz: 200
  gyro_noise_density: 1.6968e-04
render:
  edge_supersampling: 2
