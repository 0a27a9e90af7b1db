# configs/hover_3d_flow.yaml with a second sensor: the ventral one, and a
# frontal one along z_b (the body's own camera) whose fit takes the ground in
# the lower half of its view as its depth plane (rate_fit_plane_normal
# [0, 1, 0]). rigid_hover's filter takes both sensors' translations
# (ControlInput::sensors; docs/control.md, "Flow-based 6-DOF hover").
run:
  duration_s: 40
  loop_rate_hz: 100
  plant_rate_hz: 10000
  seed: 3
  output_dir: runs/hover_3d_flow_two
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
  - name: ventral
    plugin: virtual_firefly
    resolution_px: 64
    fov_deg: 90
    mount_rpy_deg: [0, -90, 0]
    flow:
      plugin: lucas_kanade
      presmooth_sigma_px: 1.0
      rate_fit: translation
      rate_fit_plane_normal: [0, 0, 1]
  - name: frontal
    plugin: virtual_firefly
    resolution_px: 64
    fov_deg: 90
    flow:
      plugin: lucas_kanade
      presmooth_sigma_px: 1.0
      rate_fit: translation
      rate_fit_plane_normal: [0, 1, 0]
imu: mems_gyro
controller:
  plugin: rigid_hover
  estimator: flow
plant:
  plugin: rigid_body
  drag_model: stroke_averaged
  integrator: rk4
  initial_position_m: [0, 0, 0.5]
