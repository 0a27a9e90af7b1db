# The hover with the whole visual system on the bridge board: the chip read,
# its flow computed (Image Interpolation in fixed point) and the hover law run
# (single precision) on the NUCLEO-F446RE, the host rendering the world and
# integrating the body. board_flow runs on board: the board computes the flow
# of each frame it reads and sends it with the frame. Both board plugins take
# the board the sensor reads (`transport: auto`) and share its link. The
# frame waits for its flow on the board: II on a 64 px region takes about
# 2 ms on the F446 (docs/hardware.md, "Flow and control on the board").
# Tests validate this file and run it on the emulated board, offscreen.
run:
  duration_s: 120
  loop_rate_hz: 100
  plant_rate_hz: 10000
  latency_s: 0.0
  seed: 1
  output_dir: runs/hover_hwil_board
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
  plugin: board_flow
  algorithm: image_interpolation
controller:
  plugin: board_hover
  design: pole_placement
plant:
  plugin: planar_body
  initial_z_m: 0.5
