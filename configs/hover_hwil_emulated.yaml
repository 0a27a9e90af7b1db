# The main job with hardware in the loop, on the emulated bench: the same
# hover as hover.yaml (LK, 64 x 64 px, 90 deg, 100 Hz, impulse gust), but the
# sensor is the FireflySmall driver (centeye_firefly). Each tick the render is
# shown on the (offscreen) stimulus display, the emulated chip sees it through
# its lens, the firmware core reads it out register by register and sends it
# over a real pseudo-terminal, and the driver takes it off the link. Hardware
# means real time: 120 s of flight take 120 s (plus the calibration pans).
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
  output_dir: runs/hover_hwil_emulated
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
