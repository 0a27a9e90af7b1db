# Finding (b) of the paper's Fig. 11: a higher frame rate gives slightly
# lower metrics, which the paper puts down to latency. With Table I's poles
# the hover loop is slow enough that the rate barely matters even with perfect
# state (docs/control.md), so the latency the rate sets has little to act on.
# This sweep places every pole 2x as far out (real and imaginary parts): LK
# with the paper's estimator at 64 px, each field of view and loop rate of
# Table I, both gusts (30 points of 120 s). Table I itself is the 1x case.
# docs/paper-reproduction.md, "Fig. 11 (b)".
# Run: build/release/bin/beeloop sweep configs/sweeps/finding_b_poles_x2.yaml -j 2
base: ../hover.yaml
set:
  run.duration_s: 120
  environment.wind_peak_mps: 3.0
  environment.wind_direction_deg: 0
  controller.derotation: none
  flow.plugin: lucas_kanade
  sensor.resolution_px: 64
  controller.poles_real: [-8, -8, -6, -6, -12, -12]
  controller.poles_imag: [6, -6, 6, -6, 12, -12]
axes:
  environment.wind: [impulse, step]
  sensor.fov_deg: [70, 90, 110]
  run.loop_rate_hz: [40, 60, 80, 100, 120]
plot:
  panels: [environment.wind]
  bars: [sensor.fov_deg, run.loop_rate_hz]
