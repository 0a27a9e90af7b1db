# Table I's space (paper Section IV) as an optimize file: its four axes as
# choices, 120 designs in the impulse gust, minimising max |X'| and the total
# power. docs/optimize.md compares the samplers on it against random search
# and the grid (scripts/optimize_benchmark.py answers each design from the
# grid's summary instead of running it: the same bytes).
# Run: build/release/bin/beeloop optimize configs/optimize/table1.yaml
base: ../hover.yaml
set:  # configs/sweeps/table1.yaml's, in its impulse gust
  run.duration_s: 120
  environment.wind: impulse
  environment.wind_peak_mps: 3.0
  environment.wind_direction_deg: 0
  controller.derotation: none
space:
  flow.plugin: [lucas_kanade, image_interpolation]
  sensor.resolution_px: [32, 64, 128, 256]
  sensor.fov_deg: [70, 90, 110]
  run.loop_rate_hz: [40, 60, 80, 100, 120]
objectives: [max_abs_velocity_mps, total_power_mW]
trials: 60
sampler: tpe
seed: 1
