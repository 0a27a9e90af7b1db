# The main job with every seeded noise source switched on: fixed-pattern and
# temporal noise in the virtual Firefly, and a noisy, biased attitude source.
# Same seed, same bytes: the configs test reruns the resolved config and
# compares the outputs byte for byte. Change run.seed for another draw.
run:
  duration_s: 30
  loop_rate_hz: 100
  seed: 7
  output_dir: runs/hover_noisy
environment:
  plugin: meadow
  wind: impulse
  wind_start_s: 2.0
  wind_peak_mps: 3.0
sensor:
  plugin: virtual_firefly
  resolution_px: 64
  fov_deg: 90
  fpn_offset_sigma_codes: 2.0
  fpn_gain_sigma: 0.02
  temporal_noise_sigma_codes: 1.0
flow:
  plugin: lucas_kanade
controller:
  plugin: hover_controller
  attitude_noise_std_rad: 0.002
  attitude_rate_noise_std_radps: 0.02
  attitude_bias_rad: 0.001
plant:
  plugin: planar_body
