# The main job with no attitude sensor (imu: none): the vehicle's psi' is the
# rate Lucas-Kanade fits to its per-pixel field about the optical axis (the
# rigid-motion model with the ground under a level sensor as its depth plane;
# docs/flow-algorithms.md, "Body rates from the flow field"), and psi is that
# rate integrated from the true psi at the start. The controller's estimator
# and the per-pixel de-rotation take them; LK works without a turn prior, with
# its 1 px prefilter (the rendered meadow's aliased detail otherwise makes
# small turns read 10-15 % low).
# The paper's future work (Section IV): yaw from the dense field, rather than
# from a separate sensor. Compare configs/hover_gyro.yaml.
run:
  duration_s: 120
  loop_rate_hz: 100
  plant_rate_hz: 10000
  latency_s: 0.0
  seed: 1
  output_dir: runs/hover_flow_rates
environment:
  plugin: meadow
  wind: impulse
  wind_start_s: 2.0
  wind_rise_s: 1.0
  wind_peak_mps: 3.0
  wind_direction_deg: 0
sensor:
  plugin: virtual_firefly
  resolution_px: 64
  fov_deg: 90
imu: none
flow:
  plugin: lucas_kanade
  presmooth_sigma_px: 1.0
  rate_fit: optical_axis
  rate_fit_plane_normal: [0, 1, 0]
controller:
  plugin: hover_controller
  design: pole_placement
plant:
  plugin: planar_body
  initial_z_m: 0.5
