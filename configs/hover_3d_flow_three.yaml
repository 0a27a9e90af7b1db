# configs/hover_3d_flow.yaml with three sensors spread evenly around the body
# (azimuths 0, 120 and 240 deg about the lift axis x_b, from the front z_b
# towards -y_b), each looking 45 deg below the horizon: the base of the
# arrangement sweep (configs/sweeps/arrangement.yaml), which switches
# sensors off (sensors.NAME.enabled) and turns them. Each fit takes the
# ground under it as its depth plane from the frame's attitude
# (rate_fit_plane: ground), so every sensor reads velocity over height at any
# tilt; rigid_hover's filter takes all three (docs/control.md, "Flow-based
# 6-DOF hover"). A mount looking at azimuth a and depression d is
# R_x(a) R_y(-d); mount_rpy_deg gives it as roll, pitch, yaw (docs/frames.md).
run:
  duration_s: 40
  loop_rate_hz: 100
  plant_rate_hz: 10000
  seed: 3
  output_dir: runs/hover_3d_flow_three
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
sensors:
  - name: a
    plugin: virtual_firefly
    resolution_px: 64
    fov_deg: 90
    mount_rpy_deg: [0, -45, 0]  # azimuth 0 (front), depression 45
    flow: &fit
      plugin: lucas_kanade
      presmooth_sigma_px: 1.0
      rate_fit: translation
      rate_fit_plane: ground
  - name: b
    plugin: virtual_firefly
    resolution_px: 64
    fov_deg: 90
    mount_rpy_deg: [112.208, 20.705, -40.893]  # azimuth 120, depression 45
    flow: *fit
  - name: c
    plugin: virtual_firefly
    resolution_px: 64
    fov_deg: 90
    mount_rpy_deg: [-112.208, 20.705, 40.893]  # azimuth 240, depression 45
    flow: *fit
imu: mems_gyro
controller:
  plugin: rigid_hover
  estimator: flow
plant:
  plugin: rigid_body
  drag_model: stroke_averaged
  integrator: rk4
  initial_position_m: [0, 0, 0.5]
