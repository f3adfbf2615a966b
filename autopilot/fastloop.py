"""The fused inner loop: all control ticks between two navigation ticks in one numba call.

Between two navigation ticks (:meth:`autopilot.vehicle.Vehicle._navigate`) only the target shaper,
the anti-swing term, the sensors step, the controller and the plant change. :func:`run_ticks` runs
``k`` such ticks in :func:`_ticks` (the same numba functions the per-tick path calls, in the same
order, on the same vectors: ``navigator._update``, ``fast.sense_noisy``, ``fast.update``,
``kernel.derivatives`` for the battery voltage, ``kernel.rk4_steps``) and then leaves the Python
objects (``Harness`` state / estimate / last output / voltages, the sensors' counter, battery voltage
and latency queue, the controller's and the shaper's vectors, the plant's scratch vectors) exactly as
ticking one by one would. The sensors' noise for the ``k`` ticks is one ``rng.normal(0, 1, 13 k)``:
numpy's ``Generator`` draws element by element, so that is the same stream as ``k`` draws of 13.

Not covered (``run_ticks`` returns False and the caller ticks one by one): a plant with angular-
acceleration noise (``Plant.step`` per step), a controller switch pending or a controller not yet
started / not prepared for this ``dt`` (the first period after arming or a switch), sensors, plant or
controller classes that override the methods fused here, a latency queue whose length disagrees with
the configuration, and a loop whose ``tick`` is replaced.
"""
# slung-sitl: kernel source
from __future__ import annotations

import os

import numpy as np
from numba import njit

from autopilot.control import fast as F
from autopilot.control.base import ControlOutput, Estimate
from autopilot.control.cascade import CascadeBase
from autopilot.control.sensors import Sensors
from autopilot.control.switching import SwitchingController
from autopilot.navigator import _update as _shaper_update
from physics import kernel as K
from physics import layout as Lx
from physics.plant import Plant, _state



def _cache_covers_callees() -> None:
    """numba stamps a cached function with its own source file only, but ``_ticks`` has the kernels
    of other files compiled into it: its cache entry must go stale when any of them changes too.
    (Numba-internal locator API; on any mismatch the default locators stay in charge.)"""
    try:
        from numba.core import caching as C

        import autopilot.navigator as nav
        this = os.path.abspath(__file__)
        deps = [os.path.abspath(m.__file__) for m in (F, K, Lx, nav)]

        class _Stamp:
            def get_source_stamp(self):
                out = []
                for path in [self._py_file, *deps]:
                    st = os.stat(path)
                    out.append(C._hash_source_file(path, st.st_mtime, st.st_size))
                return tuple(out)

            @classmethod
            def from_function(cls, py_func, py_file):
                if os.path.abspath(py_file) != this:
                    return None
                return super().from_function(py_func, py_file)

        bases = (C.UserProvidedCacheLocator, C.InTreeCacheLocator, C.UserWideCacheLocator)
        impl = getattr(C, "CacheImpl", None) or C._CacheImpl
        impl._locator_classes[0:0] = [type("Fastloop" + b.__name__, (_Stamp, b), {}) for b in bases]
    except Exception:  # pragma: no cover - another numba version
        pass


_cache_covers_callees()

NQ = F.NE + 4        # latency-queue row: the estimate vector E, then the rotor speeds
STATS = {"fused_calls": 0, "fused_ticks": 0}

# io slots (in: sensors' counter, battery voltage, has battery voltage; out: the same, t, last mode)
IO_SK, IO_VBAT, IO_HAS_VBAT, IO_T, IO_MODE = range(5)
MODE_OFF, MODE_IDLE, MODE_FLY = 0, 1, 2


@njit(cache=True)
def _ticks(k, armed, idle_phase, idle_volts,
           sh, sh_dt, v_xy, v_up, v_dn, a_xy, swing, yaw, has_yaw, yaw_rate, has_yr,
           kind, S, G, SP, cdt,
           noisy, bias, scale, N, batt_noise, batt_every, m_shell, rho, payload, lat, Q, q0,
           x, V, n, pdt, p, env, wpoly, wstart, wsurf, wbot, zero3, dx, aux, io, out):
    """``k`` control ticks from the plant state ``x`` (overwritten with the final state) at io[IO_T]
    with the held voltages ``V`` (overwritten). See the module doc; ``Q`` rows q0.. receive each tick's
    estimate, rows < q0 hold the latency queue's."""
    xb = np.empty(Lx.X.SIZE)
    E = np.empty(F.NE)
    nz = np.empty(13)
    t = io[IO_T]
    sk = int(io[IO_SK])
    vbat = io[IO_VBAT]
    has_vbat = io[IO_HAS_VBAT] != 0.0
    flags = F.F_POS | F.F_VEL
    if has_yaw:
        flags |= F.F_YAW
    if has_yr:
        flags |= F.F_YR
    mode = MODE_OFF
    vx = vy = vz = 0.0
    for i in range(k):
        if not armed:
            mode = MODE_OFF
        elif idle_phase and x[Lx.X.LANDED] > 0.5:
            mode = MODE_IDLE
        else:
            mode = MODE_FLY
        # ---- the vehicle's set-point (Vehicle._control_tick), from the state before the tick
        if mode == MODE_FLY:
            _shaper_update(sh, sh_dt, v_xy, v_up, v_dn, a_xy, 2.0)
            vx, vy, vz = sh[3], sh[4], sh[5]
            if swing > 0.0 and x[Lx.X.TAUT] > 0.5:
                vx += swing * (x[Lx.X.LVEL] - x[Lx.X.VEL])
                vy += swing * (x[Lx.X.LVEL + 1] - x[Lx.X.VEL + 1])
        # ---- Sensors.measure(state, volts)
        if not has_vbat or sk % batt_every == 0:
            K.derivatives(t, x, V, p, env, wpoly, wstart, wsurf, wbot, zero3, dx, aux)
            vbat = aux[Lx.AUX.VBUS]
            has_vbat = True
        sk += 1
        vb = vbat
        if noisy:
            for j in range(13):
                nz[j] = N[13 * i + j]
            F.sense_noisy(x, bias, scale, nz, E)
            vb = vbat + batt_noise * nz[12]
        else:
            for j in range(12):
                E[1 + j] = x[j]
        E[F.E_T] = t
        E[F.E_VBUS] = vb
        if payload:
            E[F.E_MASS] = m_shell + rho * x[Lx.X.FILL]
            E[F.E_HAS_MASS] = 1.0
        else:
            E[F.E_MASS] = 0.0
            E[F.E_HAS_MASS] = 0.0
        r = q0 + i
        for j in range(F.NE):
            Q[r, j] = E[j]
        for j in range(4):
            Q[r, F.NE + j] = x[Lx.X.ROT + j]
        # ---- controller (the estimate the latency queue hands out) or motors off / idle
        if mode == MODE_FLY:
            if lat > 0:
                ru = r - lat
                if ru < 0:
                    ru = 0
                for j in range(F.NE):
                    E[j] = Q[ru, j]
            SP[0] = sh[0]
            SP[1] = sh[1]
            SP[2] = sh[2]
            SP[3] = vx
            SP[4] = vy
            SP[5] = vz
            if has_yaw:
                SP[9] = yaw
            if has_yr:
                SP[10] = yaw_rate
            F.update(kind, S, G, E, SP, flags, cdt, out)
            for j in range(4):
                V[j] = out[j]
        else:
            vv = idle_volts if mode == MODE_IDLE else 0.0
            for j in range(4):
                V[j] = vv
        # ---- Plant.steps
        K.rk4_steps(t, x, V, pdt, n, p, env, wpoly, wstart, wsurf, wbot, zero3, xb, aux)
        t = t + n * pdt
        for j in range(Lx.X.SIZE):
            x[j] = xb[j]
    io[IO_SK] = sk
    io[IO_VBAT] = vbat
    io[IO_HAS_VBAT] = 1.0 if has_vbat else 0.0
    io[IO_T] = t
    io[IO_MODE] = mode


def _active_controller(ctrl):
    """The cascade controller whose ``update`` the loop's controller would run now, or None."""
    if type(ctrl).update is SwitchingController.update:
        if ctrl._want != ctrl.active:
            return None                       # a switch is pending: its tick runs one by one
        ctrl = ctrl.ctrls[ctrl.active]
    if not isinstance(ctrl, CascadeBase) or type(ctrl).update is not CascadeBase.update:
        return None
    return ctrl


def _estimate(row, noisy: bool, payload: bool, rotors: bool):
    """The Estimate Sensors.measure makes, from a row of the queue array (E, rotor speeds)."""
    row = row.copy()
    E = row[:F.NE]
    rs = row[F.NE:]
    vb = E[F.E_VBUS] if noisy else float(E[F.E_VBUS])   # (Sensors.measure: np.float64 when noisy)
    est = object.__new__(Estimate)
    est.__dict__.update(t=float(E[F.E_T]), pos=E[1:4], vel=E[4:7], euler=E[7:10], omega=E[10:13],
                        battery_voltage=vb, payload_mass=float(E[F.E_MASS]) if payload else None,
                        rotor_speeds=rs if rotors else None, _flat=E)
    return est


def run_ticks(loop, k: int, *, armed: bool, idle_phase: bool, idle_volts: float, shaper, speeds,
              swing: float, yaw, yaw_rate, shaper_dt: float) -> bool:
    """``k`` control ticks of :class:`autopilot.sitl.VehicleLoop` ``loop`` as
    :meth:`autopilot.vehicle.Vehicle._control_tick` would run them (motors off if not ``armed``,
    idle voltage while ``idle_phase`` and landed, else shaper + anti-swing set-point + controller).
    False (nothing done) when the fused path does not cover the situation."""
    plant, sens = loop.plant, loop.sensors
    if (type(plant).steps is not Plant.steps or type(plant).battery_voltage is not Plant.battery_voltage
            or plant.environment.noise.power > 0.0):
        return False
    if (type(sens).measure is not Sensors.measure or sens.plant is not plant
            or sens._kin != plant.kinematics or sens._batt != plant.battery_voltage):
        return False
    sh = getattr(shaper, "_s", None)
    if sh is None:
        return False
    ctrl = _active_controller(loop.controller)
    if ctrl is None:
        return False
    if armed and not (ctrl._started and ctrl._ready_dt == loop.dt):
        return False                          # (reset / _prepare happen in the per-tick update)
    c = sens.cfg
    if c is not sens._cfg_seen:
        sens._config_changed()
    lat = int(c.latency)
    queue = sens._queue
    q0 = 0
    if lat > 0:
        if queue.maxlen != lat + 1:
            return False
        q0 = len(queue)
    if int(c.battery_every) < 1:
        return False
    Q = np.empty((q0 + k, NQ))
    for j in range(q0):
        E = getattr(queue[j], "_flat", None)
        if E is None:
            return False
        Q[j, :F.NE] = E
    noisy = bool(sens._noisy)
    N = sens.rng.normal(0.0, 1.0, 13 * k) if noisy else _EMPTY
    io = np.array([float(sens._k), 0.0 if sens._vbat is None else float(sens._vbat),
                   0.0 if sens._vbat is None else 1.0, loop._state.t, -1.0])
    x = loop._state._x.copy()
    V = np.array(loop._volts, dtype=np.float64)
    out = np.empty(F.NOUT)
    v_xy, v_up, v_dn, a_xy = speeds
    _ticks(int(k), bool(armed), bool(idle_phase), float(idle_volts),
           sh, float(shaper_dt), float(v_xy), float(v_up), float(v_dn), float(a_xy), float(swing),
           0.0 if yaw is None else float(yaw), yaw is not None,
           0.0 if yaw_rate is None else float(yaw_rate), yaw_rate is not None,
           int(ctrl._kind), ctrl._S, ctrl._G, ctrl._SP, float(loop.dt),
           noisy, sens.bias, sens._scale, N, float(c.batt_noise), int(c.battery_every),
           float(sens._m_shell), float(sens._rho), bool(c.report_payload), lat, Q, q0,
           x, V, int(loop.n), float(plant.dt), plant._p, plant._env, plant._wpoly, plant._wstart,
           plant._wsurf, plant._wbot, _ZERO3, plant._dx, plant._aux, io, out)
    # ---- the Python objects as after k ticks one by one
    sens._k = int(io[IO_SK])
    sens._vbat = float(io[IO_VBAT])
    payload, rotors = bool(c.report_payload), bool(c.report_rotors)
    if lat > 0:
        first = max(q0, q0 + k - (lat + 1))
        queue.extend(_estimate(Q[r], noisy, payload, rotors) for r in range(first, q0 + k))
        loop._est = queue[0]
    else:
        loop._est = _estimate(Q[k - 1], noisy, payload, rotors)
    loop._state = _state(float(io[IO_T]), x)
    loop._k += k
    if int(io[IO_MODE]) == MODE_FLY:
        loop._out = ControlOutput(out[0:4], out[4:8], out[8:11])
        loop._volts = loop._out.voltages
    else:
        loop._out = None
        loop._volts = np.full(4, float(V[0]))
    STATS["fused_calls"] += 1
    STATS["fused_ticks"] += k
    return True


_EMPTY = np.zeros(0)
_ZERO3 = np.zeros(3)
