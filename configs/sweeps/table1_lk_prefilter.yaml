# LK's half of table1.yaml (the paper's estimator: no de-rotation, G from the
# 1 m/s calibration pans) with LK's 0.7 px Gaussian prefilter
# (flow.presmooth_sigma_px, docs/flow-algorithms.md, "Small motions on
# rendered frames"): 120 runs of 120 s, to compare with the LK rows of
# docs/data/table1_summary.csv (the same build otherwise; the prefilter is
# off by default). docs/paper-reproduction.md discusses both.
# Run: build/release/bin/beeloop sweep configs/sweeps/table1_lk_prefilter.yaml
base: ../hover.yaml
set:
  run.duration_s: 120
  environment.wind_peak_mps: 3.0
  environment.wind_direction_deg: 0
  controller.derotation: none
  flow.presmooth_sigma_px: 0.7
axes:
  flow.plugin: [lucas_kanade]
  environment.wind: [impulse, step]
  sensor.resolution_px: [32, 64, 128, 256]
  sensor.fov_deg: [70, 90, 110]
  run.loop_rate_hz: [40, 60, 80, 100, 120]
plot:
  panels: [flow.plugin, environment.wind]
  bars: [sensor.resolution_px, sensor.fov_deg, run.loop_rate_hz]
