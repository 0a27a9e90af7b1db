# The corner of Table I where one calibrated rotation gain lost the bee
# (docs/control.md, "LK at 256 px with a wide field of view"): LK at 256 px,
# every field of view, loop rate and gust of table1_derotated.yaml (30 points
# of 120 s), with the per-pixel de-rotation and LK's turn prior (beeloop 0.3.0
# and later). Compare
# docs/data/table1_derotated_summary.csv (one-gain estimator), where 18 of the
# 20 points at 90 and 110 deg hit the ground.
# Run: build/release/bin/beeloop sweep configs/sweeps/table1_lk256.yaml -j 2
base: ../hover.yaml
set:
  run.duration_s: 120
  environment.wind_peak_mps: 3.0
  environment.wind_direction_deg: 0
  controller.derotation: per_pixel
  flow.plugin: lucas_kanade
  sensor.resolution_px: 256
axes:
  environment.wind: [impulse, step]
  sensor.fov_deg: [70, 90, 110]
  run.loop_rate_hz: [40, 60, 80, 100, 120]
plot:
  panels: [environment.wind]
  bars: [sensor.fov_deg, run.loop_rate_hz]
