# Hardware in one of several sensor slots: the frontal sensor, which flies
# the hover law, is the virtual FireflySmall, and a ventral FireflySmall
# (turned -90 deg about y_s, looking down) is the Centeye chip on its
# parallel interface, here the emulated board on a pseudo-terminal
# (docs/hardware.md; the serial transport with a `port` for the bench). Its
# link's lost frames hold its flow, as the first sensor's would. The run is
# paced in real time because one of its plugins is hardware.
run:
  duration_s: 120
  loop_rate_hz: 100
  plant_rate_hz: 10000
  latency_s: 0.0
  seed: 1
  # The emulated chip runs on this host's CPUs beside the loop: missed
  # deadlines are reported as a warning (configs/hover_hwil_emulated.yaml).
  deadline_policy: warn
  output_dir: runs/hover_hwil_two_sensors
environment:
  plugin: meadow
  wind: impulse
  wind_start_s: 2.0
  wind_rise_s: 1.0
  wind_peak_mps: 3.0
  wind_direction_deg: 0
sensors:
  - name: frontal
    plugin: virtual_firefly
    resolution_px: 64
    fov_deg: 90
    flow:
      plugin: lucas_kanade
  - name: ventral
    plugin: centeye_firefly
    transport: emulated
    resolution_px: 32
    fov_deg: 90
    mount_rpy_deg: [0, -90, 0]
    frame_rate_hz: 50
    flow:
      plugin: lucas_kanade
controller:
  plugin: hover_controller
  design: pole_placement
plant:
  plugin: planar_body
  initial_z_m: 0.5
