# The 6-DOF hover of configs/hover_3d.yaml flown on the flow instead of the
# true state: one ventral sensor (turned -90 deg about y_s, looking down)
# whose Lucas-Kanade fits its translation over the ground to each frame
# pair with the gyro's rates held (flow.rate_fit: translation), a MEMS gyro
# for the attitude and body rates, and rigid_hover's Kalman filter on
# position and velocity (controller.estimator: flow; docs/control.md,
# "Flow-based 6-DOF hover"). Through the same 3-D gust and Dryden turbulence.
run:
  duration_s: 40
  loop_rate_hz: 100
  plant_rate_hz: 10000
  seed: 3
  output_dir: runs/hover_3d_flow
environment:
  plugin: meadow
  wind: impulse
  wind_start_s: 2.0
  wind_rise_s: 1.0
  wind_peak_mps: 3.0
  wind_azimuth_deg: 45
  wind_direction_deg: 10
  turbulence: dryden
  turbulence_start_s: 6.0
  turbulence_duration_s: 20.0
  turbulence_w20_mps: 2.0
  turbulence_mean_mps: 0.5
  turbulence_azimuth_deg: 45
sensor:
  plugin: virtual_firefly
  resolution_px: 64
  fov_deg: 90
  mount_rpy_deg: [0, -90, 0]
imu: mems_gyro
flow:
  plugin: lucas_kanade
  presmooth_sigma_px: 1.0
  rate_fit: translation
  rate_fit_plane_normal: [0, 0, 1]
controller:
  plugin: rigid_hover
  estimator: flow
plant:
  plugin: rigid_body
  drag_model: stroke_averaged
  integrator: rk4
  initial_position_m: [0, 0, 0.5]
