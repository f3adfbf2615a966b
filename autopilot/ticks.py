"""The control tick kernel: k control ticks of sensors, set-point, controller and plant in one compiled
call (numba). :class:`autopilot.loop.ControlLoop` is its only caller (and, through the navigation watch,
:func:`autopilot.watch.watched_ticks`).

One control tick = the sensors step (noise, bias, battery refresh, latency queue), the set-point (the
caller's, or the vehicle's target shaper advanced one period and input-shaped at the pendulum
frequency, with the anti-swing term or ALT_HOLD's level attitude), the controller step (the one
``CTRL_TYPE`` selects; a pending switch first, with its bumpless transfer) or motors off / idle voltage,
then ``physics_hz / control_hz`` plant steps holding the voltages (zero-order hold).
"""
# slung-sitl: kernel source
from __future__ import annotations

from autopilot.control import table
from autopilot.control.sensors import sense
from autopilot.layout import CMD, E, GC, IO, OUT, SC, SH, SP, SPF
from autopilot.navigator import input_shape, shaper_step
from physics import layout as Lx
from physics.integrator import noise_index, rk4_step, rk4_steps
from physics.jit import kernel

MODE_OFF, MODE_IDLE, MODE_FLY = 0, 1, 2     # IO.MODE: motors off, idle voltage, controller


@kernel
def held_noise(t, NZ, k0, ts):
    """The plant's held noise sample at time ``t`` from the window ``NZ`` (rows from index ``k0``)."""
    j = noise_index(t, ts) - k0
    j = 0 if j < 0 else (NZ.shape[0] - 1 if j >= NZ.shape[0] else j)
    return NZ[j]


@kernel
def _vehicle_setpoint(cmd, sh, sp, x, est, G, dt):
    """The vehicle's set-point for this tick into ``sp``: the target shaper ``sh`` advanced one period
    and its input shaper at the pendulum frequency of the frame (gains ``G``: mass, g) with the hanging
    mass of the estimate ``est`` (else ``CTRL_LOAD_MASS``), from the state ``x`` and the estimate
    before the tick; the shaped reference is the set-point. Returns its flags."""
    shaper_step(sh, dt, cmd[CMD.V_XY], cmd[CMD.V_UP], cmd[CMD.V_DN], cmd[CMD.A_XY], cmd[CMD.A_Z])
    m_load = est[E.MASS] if est[E.HAS_MASS] != 0.0 else G[GC.LOAD_MASS]
    input_shape(sh, dt, G[GC.G], G[GC.MASS], m_load)
    flags = SPF.POS | SPF.VEL
    for j in range(3):
        sp[SP.POS + j] = sh[SH.REF + j]
    if cmd[CMD.ALT_HOLD] != 0.0:
        # the attitude flown with the altitude (ALT_HOLD, a pilot's lean, GUIDED's angle control); level
        # with centred sticks: it drifts with the wind
        sp[SP.VEL], sp[SP.VEL + 1], sp[SP.VEL + 2] = 0.0, 0.0, sh[SH.REF_VEL + 2]
        sp[SP.ATT], sp[SP.ATT + 1] = cmd[CMD.ROLL], cmd[CMD.PITCH]
        flags |= SPF.ATT
    else:
        vx, vy, vz = sh[SH.REF_VEL], sh[SH.REF_VEL + 1], sh[SH.REF_VEL + 2]
        k = cmd[CMD.SWING]
        if k > 0.0 and x[Lx.X.TAUT] > 0.5:
            # anti-swing: move the pivot with the canister's velocity relative to the quad (from the
            # canister's own GPS/IMU), which removes the pendulum's energy: theta'' = -(g/L) theta - k theta'
            vx += k * (x[Lx.X.LVEL] - x[Lx.X.VEL])
            vy += k * (x[Lx.X.LVEL + 1] - x[Lx.X.VEL + 1])
        sp[SP.VEL], sp[SP.VEL + 1], sp[SP.VEL + 2] = vx, vy, vz
    if cmd[CMD.HAS_THRUST] != 0.0:
        # a pilot's throttle (STABILIZE): the vertical force itself, no altitude hold
        sp[SP.THRUST] = cmd[CMD.THRUST]
        flags |= SPF.THRUST
    if cmd[CMD.HAS_YAW] != 0.0:
        sp[SP.YAW] = cmd[CMD.YAW]
        flags |= SPF.YAW
    if cmd[CMD.HAS_YAW_RATE] != 0.0:
        sp[SP.YAW_RATE] = cmd[CMD.YAW_RATE]
        flags |= SPF.YAW_RATE
    return flags


@kernel
def ticks(i0, k, L, T, sh):
    """Control ticks ``i0`` .. ``k - 1`` (see the module doc) with the vehicle's target shaper ``sh``.

    ``L``, the control loop's own vectors (:class:`autopilot.loop.ControlLoop` keeps them for its
    life): ``cmd`` what the caller commands (layout CMD), ``sp`` the tick's set-point (SP), ``est``
    the estimate the controller got (E), ``x`` the plant state at ``io[IO.T]`` and ``V`` the held
    voltages (in/out), ``io`` the loop's registers (IO), ``out`` the controller's last output (OUT),
    scratch ``u0`` (a switch's hand-over voltages), ``xb``, ``dx``, and ``aux`` the plant's outputs
    and event registers.

    ``T``, what this call steps with: the controllers' state vectors ``Ss``, gains ``Gs`` and
    ``CTRL_TYPE`` ``kinds`` (slot ``io[IO.ACTIVE]`` steps; a different ``io[IO.WANT]`` is switched to
    at the first flying tick), the sensors' vector ``sn``, latency queue ``Q`` and draws ``N`` (13 per
    tick), the plant's parameter, environment and water vectors ``p``, ``env``, ``water``, its held
    noise ``NZ`` (rows from index ``k0``, sample time ``nz_ts``) if ``noisy_plant``, its step ``pdt``
    and ``n`` steps per control period ``cdt``.

    (Plain tuples, unpacked below: numba types a plain tuple of arrays at each call in its fast
    path, a named tuple in Python, ~4 us per call more.)"""
    cmd, sp, est, x, V, io, out, u0, xb, dx, aux = L
    Ss, Gs, kinds, sn, Q, N, p, env, water, NZ, k0, nz_ts, noisy_plant, pdt, n, cdt = T
    for i in range(i0, k):
        t = io[IO.T]
        if io[IO.PHASE] == 0.0:
            flags = 0
            if cmd[CMD.GIVEN] != 0.0:
                mode = MODE_FLY
                flags = int(cmd[CMD.GIVEN_FLAGS])
            elif cmd[CMD.ARMED] == 0.0:
                mode = MODE_OFF
            elif cmd[CMD.TEST] != 0.0 or (cmd[CMD.IDLE] != 0.0 and x[Lx.X.LANDED] > 0.5):
                mode = MODE_IDLE
            else:
                mode = MODE_FLY
                flags = _vehicle_setpoint(cmd, sh, sp, x, est, Gs[int(io[IO.ACTIVE])], cdt)
            sense(t, x, V, sn, Q, N[13 * i:13 * i + 13], p, env, water,
                  held_noise(t, NZ, k0, nz_ts), dx, aux, est)
            if mode == MODE_FLY:
                a, w = int(io[IO.ACTIVE]), int(io[IO.WANT])
                if w != a:
                    So = Ss[a]
                    for j in range(4):
                        u0[j] = So[SC.LUA + j]
                    table.reset(kinds[w], Ss[w], Gs[w], est, u0, True, So, True)
                    io[IO.ACTIVE] = w
                    io[IO.SWITCHED] = 1.0
                    io[IO.SW_T] = est[E.T]
            io[IO.MODE] = mode
            io[IO.FLAGS] = flags
            io[IO.PHASE] = 1.0
        mode = int(io[IO.MODE])
        if mode == MODE_FLY:
            a = int(io[IO.ACTIVE])
            S = Ss[a]
            if S[SC.PREP_DT] != cdt:
                io[IO.NEED_PREP] = 1.0
                io[IO.DONE] = i
                return
            table.step(kinds[a], S, Gs[a], est, sp, int(io[IO.FLAGS]), cdt, out)
            for j in range(4):
                V[j] = out[OUT.VOLTS + j]
        else:
            vv = cmd[CMD.IDLE_VOLTS] if mode == MODE_IDLE else 0.0
            for j in range(4):
                V[j] = cmd[CMD.TEST_V + j] if mode == MODE_IDLE and cmd[CMD.TEST] != 0.0 else vv
        if noisy_plant:             # as Plant.steps with noise: each step with its held sample
            for _ in range(n):
                rk4_step(t, x, V, pdt, p, env, water, held_noise(t, NZ, k0, nz_ts),
                         xb, aux)
                for j in range(Lx.X.SIZE):
                    x[j] = xb[j]
                t = t + pdt
        else:
            rk4_steps(t, x, V, pdt, n, p, env, water, NZ[0], xb, aux)
            for j in range(Lx.X.SIZE):
                x[j] = xb[j]
            t = t + n * pdt
        io[IO.T] = t
        io[IO.PHASE] = 0.0
    io[IO.DONE] = k
