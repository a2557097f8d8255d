# Named free cameras of fetch (data_gen.cameras): azimuth and elevation in degrees, distance
# and lookat in metres. Use one with --data.camera NAME.
searched:
  azimuth: 180.0
  elevation: 0.0
  distance: 1.387
  lookat: [0.293, -0.006, 0.484]
  note: 'python -m experiments.camera_search, 2026-12-23: min V 8.481 (own camera front: 3.286), ambiguity
    0 (1.8e-06)'
chosen:
  views:
  - azimuth: 90.0
    elevation: -90.0
    distance: 0.816
    lookat: [0.293, -0.006, 0.484]
  - azimuth: 90.0
    elevation: 0.0
    distance: 1.143
    lookat: [0.293, -0.006, 0.484]
  note: 'python -m experiments.camera_search, 2026-12-23: W 51.46 (own camera front: 14.22), ambiguity
    9.2e-07 (1.8e-06)'
mirrors_apart:
  azimuth: 45.0
  elevation: 0.0
  distance: 1.143
  lookat: [0.293, -0.006, 0.484]
  note: 'python -m experiments.camera_search, 2026-12-24: W 28.32 (own camera front: 14.22), ambiguity
    2.8e-06 (1.8e-06), least mirror distance 385 (147)'
