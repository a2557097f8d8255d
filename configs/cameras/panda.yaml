# Named free cameras of panda (data_gen.cameras): azimuth and elevation in degrees, distance
# and lookat in metres. Use one with --data.camera NAME.
searched:
  azimuth: 45.0
  elevation: 0.0
  distance: 2.367
  lookat: [0.029, 0.004, 0.532]
  note: 'python -m experiments.camera_search, 2026-12-23: min V 0.9561 (own camera side: 0.1633), ambiguity
    2.1e-05 (8.9e-06)'
