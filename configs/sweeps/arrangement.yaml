# The sensor arrangement as a design axis (paper Section IV: "the number,
# arrangement, and orientation of sensors on the body"): one, two or three
# sensors spread evenly in azimuth around the lift axis (one: the front; two:
# front and back; three: 0, 120 and 240 deg), all looking the same depression
# below the horizon (30, 60 or 90 deg: 90 is straight down), at 32 or 64 px,
# each through three seeds of the sensor noise and the turbulence, on
# configs/hover_3d_flow_three.yaml (the 3-D gust and Dryden turbulence, the
# MEMS gyro, rigid_hover's filter on the flow). 54 runs of 40 s, about 4
# minutes on 2 cores. Each case of `arrangement` switches the sensors it does
# not use off and mounts the others: a sensor at azimuth a and depression d is
# turned R_x(a) R_y(-d) from the body's camera, given as roll, pitch, yaw
# (docs/frames.md). Results: docs/sweep.md, "Sensor arrangement".
# Run: build/release/bin/beeloop sweep configs/sweeps/arrangement.yaml
base: ../hover_3d_flow_three.yaml
axes:
  arrangement:
    "1@30":
      sensors.a.mount_rpy_deg: [0, -30, 0]
      sensors.b.enabled: false
      sensors.c.enabled: false
    "2@30":
      sensors.a.mount_rpy_deg: [0, -30, 0]
      sensors.b.mount_rpy_deg: [180, 30, 0]
      sensors.c.enabled: false
    "3@30":
      sensors.a.mount_rpy_deg: [0, -30, 0]
      sensors.b.mount_rpy_deg: [116.565, 14.478, -26.565]
      sensors.c.mount_rpy_deg: [-116.565, 14.478, 26.565]
    "1@60":
      sensors.a.mount_rpy_deg: [0, -60, 0]
      sensors.b.enabled: false
      sensors.c.enabled: false
    "2@60":
      sensors.a.mount_rpy_deg: [0, -60, 0]
      sensors.b.mount_rpy_deg: [180, 60, 0]
      sensors.c.enabled: false
    "3@60":
      sensors.a.mount_rpy_deg: [0, -60, 0]
      sensors.b.mount_rpy_deg: [106.102, 25.659, -56.31]
      sensors.c.mount_rpy_deg: [-106.102, 25.659, 56.31]
    "1@90":
      sensors.a.mount_rpy_deg: [0, -90, 0]
      sensors.b.enabled: false
      sensors.c.enabled: false
    "2@90":
      sensors.a.mount_rpy_deg: [0, -90, 0]
      sensors.b.mount_rpy_deg: [180, 90, 0]
      sensors.c.enabled: false
    "3@90":
      sensors.a.mount_rpy_deg: [0, -90, 0]
      sensors.b.mount_rpy_deg: [90, 30, -90]
      sensors.c.mount_rpy_deg: [-90, 30, 90]
  resolution:
    "32": {sensors.a.resolution_px: 32, sensors.b.resolution_px: 32, sensors.c.resolution_px: 32}
    "64": {sensors.a.resolution_px: 64, sensors.b.resolution_px: 64, sensors.c.resolution_px: 64}
  run.seed: [1, 2, 3]
plot:
  panels: [resolution]
  bars: [arrangement]
