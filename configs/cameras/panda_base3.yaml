# Named free cameras of panda_base3 (data_gen.cameras): azimuth and elevation in degrees, distance
# and lookat in metres. Use one with --data.camera NAME.
searched:
  azimuth: 90.0
  elevation: -30.0
  distance: 2.107
  lookat: [0.036, -0.006, 0.437]
  note: 'python -m experiments.camera_search, 2026-12-23: min V 261.2 (own camera side: 93.86), ambiguity
    2.3e-05 (4.6e-05)'
chosen:
  azimuth: 90.0
  elevation: 0.0
  distance: 2.11
  lookat: [0.02, -0.0, 0.436]
  note: 'python -m experiments.camera_search, 2026-12-23: W 68.16 (own camera side: 44.46), ambiguity
    3.7e-05 (4.6e-05)'
mirrors_apart:
  azimuth: 135.0
  elevation: -30.0
  distance: 2.107
  lookat: [0.036, -0.006, 0.437]
  note: 'python -m experiments.camera_search, 2026-12-24: W 52.72 (own camera side: 44.46), ambiguity
    0 (4.6e-05), least mirror distance 242 (67.6)'
worst_states:
  views:
  - azimuth: 135.0
    elevation: 0.0
    distance: 2.107
    lookat: [0.036, -0.006, 0.437]
  - azimuth: 45.0
    elevation: -30.0
    distance: 2.107
    lookat: [0.036, -0.006, 0.437]
  note: 'python -m experiments.camera_search, 2026-12-24: W 51.83 (own camera side: 44.46), ambiguity
    0 (4.6e-05), least mirror distance 181 (67.6), W10 27.69 (10.54)'
