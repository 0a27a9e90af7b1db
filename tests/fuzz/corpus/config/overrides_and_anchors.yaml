# Hand-made seed (docs/fuzzing.md): anchors, a merge key and --set overrides
# (config_fuzzer.cpp passes each `#--set` line as an override).
#--set run.duration_s=0.5
#--set sensor.resolution_px=32
#--set flow.plugin=image_interpolation
run: &run {duration_s: 2, loop_rate_hz: 100, seed: 7, clock: virtual, plot: false}
environment: {plugin: meadow}
sensor: {plugin: virtual_firefly, resolution_px: 64}
flow: {plugin: lucas_kanade}
controller: {plugin: hover_controller}
plant: {plugin: planar_body}
