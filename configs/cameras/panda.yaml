# Named free cameras of panda (data_gen.cameras): azimuth and elevation in degrees, distance
# and lookat in metres. Use one with --data.camera NAME.
searched:
  azimuth: 45.0
  elevation: 0.0
  distance: 2.367
  lookat: [0.029, 0.004, 0.532]
  note: 'python -m experiments.camera_search, 2026-12-23: min V 0.9561 (own camera side: 0.1633), ambiguity
    2.1e-05 (8.9e-06)'
chosen:
  azimuth: 90.0
  elevation: -30.0
  distance: 2.341
  lookat: [0.014, 0.018, 0.535]
  note: 'python -m experiments.camera_search, 2026-12-23: W 6.973 (own camera side: 3.831), ambiguity
    1.4e-05 (8.9e-06)'
marker_worst_states:
  azimuth: 45.0
  elevation: -30.0
  distance: 2.299
  lookat: [0.089, 0.088, 0.527]
  note: 'python -m experiments.camera_search, 2026-12-24: W 11.1 (own camera side: 8.531), ambiguity 1.8e-06
    (0), least mirror distance 49.1 (35.4), W10 4.718 (2.838)'
