# configs/hover_3d_flow.yaml with the accelerometer of the gyro's part
# (imu: mems_imu, the ICM-42688-P's 6 axes): rigid_hover's filter predicts
# the velocity with what the accelerometer reads, the wind's push included,
# instead of the commanded thrust alone (controller.estimator_prediction:
# auto takes it). The velocity error over the run falls from 0.045 to
# 0.018 m/s RMS (docs/control.md, "Flow-based 6-DOF hover").
run:
  duration_s: 40
  loop_rate_hz: 100
  plant_rate_hz: 10000
  seed: 3
  output_dir: runs/hover_3d_flow_imu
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
imu: mems_imu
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
