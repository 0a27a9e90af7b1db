# The main job with a second sensor on the body (sensors:): the paper's
# frontal sensor (along z_b, the body's own camera) flies the hover law as in
# configs/hover.yaml, and a ventral one (turned -90 deg about y_s, looking
# down along -x_b) at half the frame rate and 32 px records its own flow
# (ventral_flow_x_px_per_s, ...) and the rate its LK fits to the ground.
# The controller receives both (ControlInput::sensors); hover_controller flies
# on the first. Every sensor's cost adds to the design's.
run:
  duration_s: 120
  loop_rate_hz: 100
  plant_rate_hz: 10000
  latency_s: 0.0
  seed: 1
  output_dir: runs/hover_two_sensors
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
    plugin: virtual_firefly
    resolution_px: 32
    fov_deg: 90
    mount_rpy_deg: [0, -90, 0]
    frame_rate_hz: 50
    flow:
      plugin: lucas_kanade
      presmooth_sigma_px: 1.0
      rate_fit: optical_axis
controller:
  plugin: hover_controller
  design: pole_placement
plant:
  plugin: planar_body
  initial_z_m: 0.5
