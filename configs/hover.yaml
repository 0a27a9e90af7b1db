# The main job: the paper's middle configuration (Section III, Fig. 10):
# Lucas-Kanade, 64 x 64 px, 90 deg field of view, 100 Hz loop, an impulse
# gust along X of 3 m/s peak, 120 s of virtual time, starting in hover.
run:
  duration_s: 120
  loop_rate_hz: 100
  plant_rate_hz: 10000
  latency_s: 0.0
  seed: 1
  output_dir: runs/hover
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
flow:
  plugin: lucas_kanade
controller:
  plugin: hover_controller
  design: pole_placement
plant:
  plugin: planar_body
  initial_z_m: 0.5
