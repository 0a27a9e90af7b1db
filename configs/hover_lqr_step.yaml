# A variation on the main job: the LQR design instead of pole placement, and
# the step gust of Fig. 5 (rise over 1 s, then hold 3 m/s) instead of the
# impulse, at a 60 Hz loop. (With Image Interpolation at 110 deg this LQR
# design loses the bee in the step gust while pole placement holds it; see
# docs/control.md.)
run:
  duration_s: 30
  loop_rate_hz: 60
  seed: 2
  output_dir: runs/hover_lqr_step
environment:
  plugin: meadow
  wind: step
  wind_start_s: 2.0
  wind_rise_s: 1.0
  wind_peak_mps: 3.0
sensor:
  plugin: virtual_firefly
  resolution_px: 64
  fov_deg: 90
flow:
  plugin: lucas_kanade
controller:
  plugin: hover_controller
  design: lqr
plant:
  plugin: planar_body
  integrator: rk4
