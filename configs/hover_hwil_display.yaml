# The emulated bench through a real display server: the hover of hover.yaml
# with centeye_firefly, its stimulus shown fullscreen in a window on an X
# display (DISPLAY; tests start their own Xvfb), and the emulated chip reading
# the displayed pixels back from the X server's screen, as the real chip
# looks at the monitor: render -> X window -> emulated chip -> pty -> driver
# -> flow -> control. On a bench, set transport: serial and the monitor's
# output (display_output) and the rectangle the lens sees (display_rect_px).
#
# The loop runs at 100 Hz, faster than a 60 Hz monitor (and Xvfb's 60 Hz
# vblank timer) can show frames at its vertical blanks; so display_vsync is
# off here and each tick's frame is shown at once (tearing, on a panel). On a
# bench with vsync, run the loop at the monitor's refresh rate (or use a
# 120 Hz+ monitor), or it waits a refresh for every frame.
run:
  duration_s: 120
  loop_rate_hz: 100
  plant_rate_hz: 10000
  latency_s: 0.0
  seed: 1
  # The emulated chip runs on this host's CPUs beside the loop, so a busy
  # machine (CI runs tests two at a time) makes ticks late that a bench would
  # not: missed deadlines are reported as a warning here. Bench configs keep
  # the hardware default, deadline_policy: auto, which fails such a run.
  deadline_policy: warn
  output_dir: runs/hover_hwil_display
environment:
  plugin: meadow
  wind: impulse
  wind_start_s: 2.0
  wind_rise_s: 1.0
  wind_peak_mps: 3.0
  wind_direction_deg: 0
sensor:
  plugin: centeye_firefly
  transport: emulated
  display: x11
  display_name: ""
  display_vsync: false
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
