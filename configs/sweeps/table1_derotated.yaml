# The paper's design-space sweep (Section IV, Table I): 2 algorithms x 4
# resolutions x 3 fields of view x 5 loop rates x 2 wind models = 240 runs of
# 120 s, gusts along X with a 3 m/s peak. Fig. 11 groups them by algorithm and
# wind model (panels) and shows one box per resolution, field of view and loop
# rate. Run: build/release/bin/beeloop sweep configs/sweeps/table1.yaml
# (docs/sweep.md: 38 minutes on 2 cores here, 256 px points the longest).
#
# This file: the same grid with beeloop's estimator, which also subtracts the
# flow of yaw per pixel, psi' x r, before the mean (docs/control.md), and
# gives every flow algorithm the gyro's turn between frames as its
# linearisation point (flow.turn_prior: LK has it by default; Image
# Interpolation needs it at wide, fine images, docs/flow-algorithms.md);
# table1.yaml is the paper's estimator (no de-rotation, II without a prior).
base: ../hover.yaml
set:
  run.duration_s: 120
  environment.wind_peak_mps: 3.0
  environment.wind_direction_deg: 0
  controller.derotation: per_pixel
  flow.turn_prior: true
axes:
  flow.plugin: [lucas_kanade, image_interpolation]
  environment.wind: [impulse, step]
  sensor.resolution_px: [32, 64, 128, 256]
  sensor.fov_deg: [70, 90, 110]
  run.loop_rate_hz: [40, 60, 80, 100, 120]
plot:
  panels: [flow.plugin, environment.wind]
  bars: [sensor.resolution_px, sensor.fov_deg, run.loop_rate_hz]
