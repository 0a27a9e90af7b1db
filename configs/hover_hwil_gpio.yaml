# The main job with the FireflySmall wired straight to this host's GPIO
# header (a Raspberry-Pi-class bench; hardware/README.md has the wiring): the
# chip layer runs here and drives D0-D7, WNR and CS through the Linux GPIO
# character device, with the kernel's pull-ups on D0-D7 while it reads them.
# Line offsets are those of /dev/gpiochip0 on a Raspberry Pi 4 (BCM
# numbering): D0-D7 on GPIO 5, 6, 13, 19, 26, 16, 20, 21, WNR on 23, CS on
# 24; change them to your wiring. The rendered world is shown full screen on
# the bench's monitor (display: x11), which the chip looks at. Bit-banged
# GPIO is slow (10 ioctls, ~23 us a superpixel at 2 us an ioctl): 4 x 4
# binning reads the 64 px region as 16 x 16 superpixels in about 7 ms, inside
# the 10 ms tick. Check the wiring first with
# `beeloop hardware probe configs/hover_hwil_gpio.yaml`.
# Tests validate this file and run it through the same GPIO driver on an
# emulated GPIO chip (transport: emulated_gpio), offscreen.
run:
  duration_s: 120
  loop_rate_hz: 100
  plant_rate_hz: 10000
  latency_s: 0.0
  seed: 1
  output_dir: runs/hover_hwil_gpio
environment:
  plugin: meadow
  wind: impulse
  wind_start_s: 2.0
  wind_rise_s: 1.0
  wind_peak_mps: 3.0
  wind_direction_deg: 0
sensor:
  plugin: centeye_firefly
  transport: gpio
  gpio_chip: /dev/gpiochip0
  gpio_data_lines: [5, 6, 13, 19, 26, 16, 20, 21]
  gpio_wnr_line: 23
  gpio_cs_line: 24
  display: x11
  display_name: ""
  display_output: ""
  display_fullscreen: true
  resolution_px: 64
  bin_rows: 4
  bin_cols: 4
  frame_timeout_s: 0.1
  fov_deg: 90
flow:
  plugin: lucas_kanade
controller:
  plugin: hover_controller
  design: pole_placement
plant:
  plugin: planar_body
  initial_z_m: 0.5
