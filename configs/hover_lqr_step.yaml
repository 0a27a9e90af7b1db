# A variation on the main job: the LQR design instead of pole placement, and
# the step gust of Fig. 5 (rise over 1 s, then hold 3 m/s) instead of the
# impulse, at a 60 Hz loop.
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
  # R by Bryson's rule with 0.25 m g of thrust (the default) and 0.02 uN m of
  # torque, five times less than the default 0.1 uN m. With the default the
  # fastest attitude pole is at -76 1/s, beyond what a 60 Hz loop with one
  # period of delay can hold: torque chattered between its limits in 69 % of
  # ticks with psi' up to 6.7 rad/s (metrics.json: torque_limit_fraction,
  # max_abs_psidot_radps). With 0.02 uN m the attitude poles are -10.7 (double)
  # and -5.2 1/s, nothing saturates, and the design also holds Image
  # Interpolation at 110 deg, which the default lost (docs/control.md).
  # The thrust entry is 1 / (0.25 m g)^2 for this 0.5 g body: change it with mass_mg.
  lqr_r_diag: [665031, 2.5e15]
plant:
  plugin: planar_body
  integrator: rk4
