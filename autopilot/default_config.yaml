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
# The plant (physics.PlantParams sections: vehicle, motor, rotor, cable, canister, contact, frame, ...): the
# seed's constants with the realistic terms beyond the seed switched on (docs/physics.md, "Realistic terms").
# A --config file's `plant:` keys override these one by one; `plant: seed` flies the seed's model.
plant:
  motor: {gyro_inertia: 1}                 # gyroscopic inertia J_P - N J_M (the seed's J_TP is 56 % larger)
  rotor: {ground_effect: 1, inflow: 1, drag: 3.4e-4}   # the quadrotor's ground/water-surface effect, thrust vs inflow, rotor drag
  cable: {elastic: 1}                      # a 2 kN nylon cord: snatch peaks show in the tension telemetry
  contact: {legs: 1, water_is_ground: 0}   # compliant legs (bounce, tip-over); the water holds nothing up
sim:
  physics_hz: 500
  control_hz: 500
  nav_hz: 50
  seed: 0
# params: {}           # parameter-table overrides (e.g. CTRL_TYPE: 0)
