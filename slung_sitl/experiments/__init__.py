"""The thesis' chapter 4 (PID vs PD-ADRC) with numbers, and beyond: ``slung-sitl experiments``.

    slung-sitl experiments --out build/experiments --workers 2 [--only 4.2] [--seeds 5]
                           [--docs docs/experiments] [--duration S]

Both controllers fly the same plant (``PlantParams.from_seed()``, ERRATA physics, docs/thesis.md), the same
disturbances, ideal sensors (the thesis is noise-free except 4.3's injected angular-acceleration
noise). Scenarios (see docs/experiments.md for the reasoning behind each choice):

* ``4.1-phi0.04``, ``4.1-phi0.4``: attitude set-point (X/Y loops off, ``Setpoint.attitude``), Z held;
  thesis wind from t = 0; the canister is dipped at t = 10 s by a 0.15 m minimum-jerk descent whose
  timing puts the hanging canister's bottom on the pool surface (z_w = -0.40 m) at exactly 10 s.
* ``4.2-x0.1/0.3/0.4``: spatial step (X, 0, 0) at t = 0 after a 5 s settle, canister submerged in a
  pool (z_w = -0.25 m) from the start, wind and current from t = 12 s (``FluidLaw.t_on``).
* ``4.3-ts0.1``, ``4.3-ts0.005``: trajectory (X 0->1 m, Y 0->0.5 m over 2..8 s, then a descent to
  Z = -0.5 m over 10..16 s that dips the canister into a pool at z_w = -0.75 m), thesis wind and
  current, band-limited white noise of power 0.005 at sample time 0.1 s / 0.005 s on the three Euler
  angle accelerations (sigma = sqrt(P/Ts), ERRATA 21), seeded.
* ``hold-full``, ``hold-empty``: 60 s position hold over the sample point, canister in the current.
* ``4.1w-phi0.04``, ``4.1w-phi0.4``: the second reading of 4.1: canister in the water from t = 0
  (as 4.2), current switched on at t = 10 s (``FluidLaw.t_on``), Z held at 0 exactly.
* ``4.3-clean``: 4.3 without noise, the reference for the noise-induced error.
* ``sweep-x-<s>``: 4.2 conditions with X steps 0.1..8 m; ``sweep-phi-<s>``: 4.1w conditions with
  phi set-points 0.04..1.1 rad (tilt limit raised to 1.3 rad).

The canister is **full** (523.6 ml, 0.617 kg) in the thesis scenarios: submerged, its apparent weight
(6.05 N - 5.06 N buoyancy = 0.99 N) equals the thesis' 0.1 kg canister's weight in air, so the cable
stays taut as in the thesis' rigid-rod model; an empty canister floats (ERRATA §4) and the cable
would go slack. Sim time only (no wall clock inside a run) and seeded generators; the wall clock is
read only for progress and timing output.

Modules, in the order a run goes through them: ``scenarios`` (the table, set-points), ``simulate``
(one run through ``autopilot.loop.ControlLoop``), ``metrics`` (numbers of a run), ``jobs`` (run specs,
the process pool), ``tables`` (CSV and Markdown), ``figures`` (matplotlib), ``claims`` (the thesis'
claims and their verdicts), ``cli`` (the command), ``bench`` (its wall time), ``tuning`` (the gain
tuner that produced the controllers' defaults).
"""
