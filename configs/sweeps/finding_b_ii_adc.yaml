# Finding (b) of the paper's Fig. 11 for Image Interpolation: in Table I II's
# max |X'| rises with the frame rate, most at 32 px and 110 deg, where a
# frame's shift is a few hundredths of a pixel (docs/paper-reproduction.md,
# "Fig. 11 (b)"). Is that the 8-bit ADC rounding away small per-frame
# changes? This sweep runs Table I's II points at 32 and 64 px twice: with
# the 8-bit image (the `8bit` case: Table I's own settings, the same bytes
# per run) and with the sensor's response before the ADC (`unquantised`:
# virtual_firefly keep_response, flow input: response). Both gusts, every
# field of view and rate: 120 points of 120 s.
# Run: build/release/bin/beeloop sweep configs/sweeps/finding_b_ii_adc.yaml -j 2
base: ../hover.yaml
set:
  run.duration_s: 120
  environment.wind_peak_mps: 3.0
  environment.wind_direction_deg: 0
  controller.derotation: none
  flow.plugin: image_interpolation
axes:
  adc:
    8bit: {}
    unquantised: {sensor.keep_response: true, flow.input: response}
  environment.wind: [impulse, step]
  sensor.resolution_px: [32, 64]
  sensor.fov_deg: [70, 90, 110]
  run.loop_rate_hz: [40, 60, 80, 100, 120]
plot:
  panels: [adc, environment.wind]
  bars: [sensor.resolution_px, sensor.fov_deg, run.loop_rate_hz]
