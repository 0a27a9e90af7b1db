# LK's half of table1.yaml (the paper's estimator, both gusts, every
# resolution, field of view and loop rate: 120 points of 120 s) with OpenCV's
# pyramidal LK, the paper's LK, as closely as its text lets it be rebuilt
# (docs/flow-algorithms.md, "Lucas-Kanade (OpenCV reference)"): OpenCV's
# default window (21 px), pyramid (3 levels), iterations (30 or 0.01 px) and
# eigenvalue threshold, points with status 0 dropped, the rest averaged, and
# no turn prior (the paper has no gyro in its flow). One departure, for cost:
# a 32 x 32 grid of points at every resolution (grid_points), not every pixel
# (1.19 s a frame at 256 px, docs/flow-cost.md; on the grid about 4 ms).
# Run: build/release/bin/beeloop sweep configs/sweeps/table1_lk_opencv.yaml -j 2
base: ../hover.yaml
set:
  run.duration_s: 120
  environment.wind_peak_mps: 3.0
  environment.wind_direction_deg: 0
  controller.derotation: none
  flow.plugin: lucas_kanade_opencv
  flow.turn_prior: false
  flow.grid_points: 32
axes:
  environment.wind: [impulse, step]
  sensor.resolution_px: [32, 64, 128, 256]
  sensor.fov_deg: [70, 90, 110]
  run.loop_rate_hz: [40, 60, 80, 100, 120]
plot:
  panels: [environment.wind]
  bars: [sensor.resolution_px, sensor.fov_deg, run.loop_rate_hz]
