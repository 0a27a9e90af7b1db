# The 3-D case the paper names as its next study (Section II): the 6-DOF
# flapping-wing body (stroke-averaged drag, Fuller et al. 2014) hovering under
# the 6-DOF LQR on the true state (the paper designs its K "assuming perfect
# state information"; flow-based 3-D estimation is for later), through a 1-cos
# impulse gust of 3 m/s from azimuth 45 deg and 10 deg above the horizontal,
# then 20 s of Dryden turbulence with a 0.5 m/s mean wind.
run:
  duration_s: 40
  loop_rate_hz: 100
  plant_rate_hz: 10000
  seed: 3
  output_dir: runs/hover_3d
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
flow:
  plugin: lucas_kanade
controller:
  plugin: rigid_hover
plant:
  plugin: rigid_body
  drag_model: stroke_averaged
  integrator: rk4
  initial_position_m: [0, 0, 0.5]
