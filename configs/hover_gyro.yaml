# The main job with the vehicle's own attitude source: a MEMS rate gyro
# (imu: mems_gyro, TDK InvenSense ICM-42688-P noise density, 5 deg/h bias
# instability; docs/sensor.md) integrated into psi, instead of the true
# attitude the paper's estimator reads. The controller's estimator, LK's turn
# prior and the de-rotation all take the gyro's psi and psi'. Same seed, same
# bytes.
run:
  duration_s: 120
  loop_rate_hz: 100
  plant_rate_hz: 10000
  latency_s: 0.0
  seed: 1
  output_dir: runs/hover_gyro
environment:
  plugin: meadow
  wind: impulse
  wind_start_s: 2.0
  wind_rise_s: 1.0
  wind_peak_mps: 3.0
  wind_direction_deg: 0
sensor:
  plugin: virtual_firefly
  resolution_px: 64
  fov_deg: 90
imu:
  plugin: mems_gyro
flow:
  plugin: lucas_kanade
controller:
  plugin: hover_controller
  design: pole_placement
plant:
  plugin: planar_body
  initial_z_m: 0.5
