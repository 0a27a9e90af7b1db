# A small sweep to try the tool: 2 algorithms x 2 wind models x 2 resolutions
# x 2 fields of view = 16 runs of 20 s at 100 Hz (about a minute on 2 cores).
# Run: build/release/bin/beeloop sweep configs/sweeps/quick.yaml
base: ../hover.yaml
set:
  run.duration_s: 20
axes:
  flow.plugin: [lucas_kanade, image_interpolation]
  environment.wind: [impulse, step]
  sensor.resolution_px: [32, 64]
  sensor.fov_deg: [70, 110]
plot:
  panels: [flow.plugin, environment.wind]
  bars: [sensor.resolution_px, sensor.fov_deg]
