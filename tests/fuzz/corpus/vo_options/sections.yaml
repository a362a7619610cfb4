# frontend options (frontend/vo_options_yaml.h)
vo:
  pyramid_levels: 5
  window_keyframes: 7
  max_active_points: 2000
  refine_photometric_sigma: 0.5
  dso_keyframe_dropping: true
selector:
  target_points: 2000
tracker:
  num_levels: 5
  max_iterations: 20
  huber_threshold: 9.0
