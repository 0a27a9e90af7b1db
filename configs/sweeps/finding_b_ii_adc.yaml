# Finding (b) of the paper's Fig. 11 for Image Interpolation: in Table I II's
# max |X'| rises with the frame rate, most at 32 px and 110 deg, where a
# frame's shift is a few hundredths of a pixel (docs/paper-reproduction.md,
# "Fig. 11 (b)"). Is that the 8-bit ADC rounding away small per-frame
# changes? This sweep runs Table I's II points at 32 and 64 px with the flow
# reading the sensor's response before the ADC (virtual_firefly
# keep_response, flow input: response); everything else is Table I's, whose
# own II points are the 8-bit side. Both gusts, every field of view and
# rate: 60 points of 120 s. Compare: benchmarks/finding_b_adc.py.
# Run: build/release/bin/beeloop sweep configs/sweeps/finding_b_ii_adc.yaml -j 2
base: ../hover.yaml
set:
  run.duration_s: 120
  environment.wind_peak_mps: 3.0
  environment.wind_direction_deg: 0
  controller.derotation: none
  flow.plugin: image_interpolation
  sensor.keep_response: true
  flow.input: response
axes:
  environment.wind: [impulse, step]
  sensor.resolution_px: [32, 64]
  sensor.fov_deg: [70, 90, 110]
  run.loop_rate_hz: [40, 60, 80, 100, 120]
plot:
  panels: [environment.wind]
  bars: [sensor.resolution_px, sensor.fov_deg, run.loop_rate_hz]
