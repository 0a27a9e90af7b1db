# Hand-made seed (after environment/test/scene_test.cpp): every section.
background_rgb: [0.1, 0.2, 0.3]
ambient: 0.25
sun_direction: [0, 0, 2]
sky:
  generated: {zenith_rgb: [0, 0, 1], horizon_rgb: [0.8, 0.8, 1]}
ground:
  height_map: h.png
  texture: ../tex/g.png
  size_m: [10, 20]
  center_m: [1, 2]
  height_scale_m: 3
  base_m: -0.5
  grid: [5, 7]
  texture_tile_m: 4
models:
  - file: flower.3ds
    position_m: [1, 2, 3]
    rpy_deg: [0, 0, 90]
    scale: 0.5
  - file: /abs/rock.obj
    axis_angle: {axis: [0, 0, 1], angle_deg: 90}
    scale: [1, 2, 3]
