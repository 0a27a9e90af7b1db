# Hand-made seed: every key of a sweep file, quoted and plain values.
base: ../hover.yaml
set:
  run.duration_s: 1
  run.plot: false
axes:
  flow.plugin: [image_interpolation, lucas_kanade]
  sensor.resolution_px: [32, 64]
  run.output_dir: ["a b", 'c#d']
plot:
  panels: [flow.plugin]
  bars: [sensor.resolution_px]
