# A design space too large to grid (docs/optimize.md): seven axes of the
# planar hover job, four of them continuous or fine-grained. The chip's
# 128 px array binned 1-8 either way (the resolution), the field of view, the
# frame rate, Lucas-Kanade's window and prefilter, and one scale on all the
# controller's poles; minimise max |X'|, the convergence time and the total
# power. Runs are shortened to 8 s (the gust comes at 2 s and most designs
# settle by 6 s; one that never does scores 8 s).
# Run: build/release/bin/beeloop optimize configs/optimize/design.yaml
base: ../hover.yaml
set:
  run.duration_s: 8
  sensor.resolution_px: 128
space:
  sensor.bin_rows: [1, 2, 4, 8]
  sensor.bin_cols: [1, 2, 4, 8]
  sensor.fov_deg: {float: [50, 130]}
  run.loop_rate_hz: {int: [20, 200]}
  flow.window_px: {int: [3, 11], step: 2}
  flow.presmooth_sigma_px: {float: [0, 2]}
  controller.pole_scale: {float: [0.5, 2], log: true}
objectives: [max_abs_velocity_mps, convergence_time_s, total_power_mW]
trials: 200
sampler: tpe
seed: 1
