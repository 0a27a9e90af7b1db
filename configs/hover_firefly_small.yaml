# The paper's hover job (configs/hover.yaml) on the real chip's array: the
# FireflySmall's 128 rows x 256 columns of square pixels, binned 2 x 4
# (M = 2 rows, N = 4 columns per superpixel) into a 64 x 64 image of
# superpixels twice as wide as high. 90 deg across the columns; the rows
# then see 53.13 deg (docs/sensor.md).
run:
  duration_s: 120
  loop_rate_hz: 100
  plant_rate_hz: 10000
  latency_s: 0.0
  seed: 1
  output_dir: runs/hover_firefly_small
environment:
  plugin: meadow
  wind: impulse
  wind_start_s: 2.0
  wind_rise_s: 1.0
  wind_peak_mps: 3.0
  wind_direction_deg: 0
sensor:
  plugin: virtual_firefly
  array: firefly_small
  bin_rows: 2
  bin_cols: 4
  fov_deg: 90
flow:
  plugin: lucas_kanade
controller:
  plugin: hover_controller
  design: pole_placement
plant:
  plugin: planar_body
  initial_z_m: 0.5
