# The main job with the real FireflySmall on a bridge board (NUCLEO-F446RE
# running hardware/firmware/board/stm32f4) on a USB serial port: the hover of
# hover.yaml with the chip in the loop. The rendered world is shown full
# screen on the bench's monitor (display: x11; display_output picks the
# monitor, display_rect_px the part of it the lens sees), and the chip looks
# at it, as in the paper's Fig. 5. Check the board first with
# `beeloop hardware probe configs/hover_hwil_serial.yaml`, and the display's
# lag with `beeloop calibrate latency`. The link's rate is agreed with the
# board: it reports its own at identify, and another is refused.
# Tests validate this file and run it on the emulated board, offscreen.
run:
  duration_s: 120
  loop_rate_hz: 100
  plant_rate_hz: 10000
  latency_s: 0.0
  seed: 1
  output_dir: runs/hover_hwil_serial
environment:
  plugin: meadow
  wind: impulse
  wind_start_s: 2.0
  wind_rise_s: 1.0
  wind_peak_mps: 3.0
  wind_direction_deg: 0
sensor:
  plugin: centeye_firefly
  transport: serial
  device: /dev/ttyACM0
  baud: 2000000
  display: x11
  display_name: ""
  display_output: ""
  display_fullscreen: true
  frame_timeout_s: 0.1
  resolution_px: 64
  fov_deg: 90
flow:
  plugin: lucas_kanade
controller:
  plugin: hover_controller
  design: pole_placement
plant:
  plugin: planar_body
  initial_z_m: 0.5
