# slung-sitl embedded default configuration (used by `slung-sitl run` without --config).
# Site: the Round Pond, Kensington Gardens, London; home on the east shore.
site: default
# Calm air; the thesis' (chapter 4) water current in the pond drags the canister when it is dipped.
environment:
  preset: calm
  current:
    speed: 0.7
    speed_sines: [[0.01, 3.0, 0.0], [0.08, 0.1, 0.0]]
    azimuth_deg: 30.0
    azimuth_sines: [[5.0, 0.05, 0.0], [3.0, 0.1, 0.0]]
    polar_deg: 90.0
# plant: {}            # physics.PlantParams sections (vehicle, motor, cable, canister, ...) to override
sim:
  physics_hz: 1000
  control_hz: 500
  nav_hz: 50
  seed: 0
# params: {}           # parameter-table overrides (e.g. CTRL_TYPE: 0)
