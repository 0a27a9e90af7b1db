# Finding (e) of the paper's Fig. 11: with a step gust, II's max |X'| is an
# "inverse parabola" in resolution. Table I's gust rises over 1 s, a length
# the paper does not give; this sweep asks whether the shape depends on it:
# II with the paper's estimator, the step gust rising over 0.25, 1 and 3 s,
# every resolution and field of view of Table I at 80 Hz (36 points of 120 s).
# docs/paper-reproduction.md, "Fig. 11 (e)".
# Run: build/release/bin/beeloop sweep configs/sweeps/finding_e_rise.yaml -j 2
base: ../hover.yaml
set:
  run.duration_s: 120
  environment.wind_peak_mps: 3.0
  environment.wind_direction_deg: 0
  controller.derotation: none
  flow.plugin: image_interpolation
  environment.wind: step
  run.loop_rate_hz: 80
axes:
  environment.wind_rise_s: [0.25, 1, 3]
  sensor.resolution_px: [32, 64, 128, 256]
  sensor.fov_deg: [70, 90, 110]
plot:
  panels: [environment.wind_rise_s]
  bars: [sensor.resolution_px, sensor.fov_deg]
