"""Watched navigation periods: the periods in which the vehicle's navigation tick has nothing to do run
in one compiled call that stops at the first period boundary where a rule would act.

Most navigation ticks change nothing: hovering, flying to a GUIDED target or sitting on the ground, the
tick only checks the failsafes, the crash registers and the landed flag, and the flight recorder samples
at 10 Hz (inside a run, from the onboard log's rows the run writes at each boundary:
:meth:`autopilot.recorder.FlightRecorder.sample_rows`). After such a tick :meth:`NavigationWatch.bounds`
asks each rule for the bounds inside which it would do nothing (the failsafes: the voltage on the same
side of ``BATT_LOW_VOLT`` / ``BATT_CRT_VOLT``, the charge under the next capacity limit, the estimate on
the same side of every fence's limits; the crash checks: the plant's event registers unchanged, no tilt
past the tip angle on the ground; SMART_RTL's path: the estimate closer to its last point than
SRTL_ACCURACY) and for the first time a timer falls due (a battery timer, the auto-disarm, the radio's
timeout); :func:`watched_ticks` then runs the periods, evaluating the plant's outputs at each boundary
as the tick would, and stops before the first boundary outside the bounds, where the Python tick runs. A
landing's descent is watched with its step at each boundary (:mod:`autopilot.landing`), a take-off up to
the boundary where it completes; an RTL's legs, a mode with work at every tick (AUTO's mission) or a
velocity target are not watched. The bounds err on the safe side: a stop for nothing costs a tick, never a
difference. The flight is the same bit for bit as one call per period (``Vehicle.watch_periods =
False``; ``tests/autopilot/test_watched_periods.py``).

Everything of the watch is here: the vector :data:`NW`, the bounds of each rule, the kernels. The
rules themselves keep their one implementation (:mod:`autopilot.failsafe`, :mod:`autopilot.crash`,
the vehicle's auto-disarm); a watch lives inside one ``Vehicle.advance`` call.
"""
# slung-sitl: kernel source
from __future__ import annotations

import math

import numpy as np

from autopilot import fence as F
from autopilot.landing import LAND_TARGET_LEAD, land_step, range_down
from autopilot.layout import E, IO, OUT, SH
from autopilot.logrow import write_row
from autopilot.ticks import held_noise, ticks
from physics import layout as Lx
from physics.dynamics import derivatives
from physics.jit import kernel
from physics.layout import layout

NW = layout(
    "NW",
    ("PERIOD", 1),     # control ticks per navigation period
    ("T_DUE", 1),      # s, a rule falls due at the first boundary with t + 1e-9 >= T_DUE (inf: none)
    ("V_LOW", 1), ("V_LOW_BELOW", 1),   # V, a voltage threshold (<= 0: off) and 1 if the last tick read
    ("V_CRT", 1), ("V_CRT_BELOW", 1),   #    the battery below it: a crossing either way stops the run
    ("CHG_MAX", 1),    # C, charge drawn above which a capacity limit trips
    ("HOME", 3),       # m, ENU
    ("DH_MIN", 1), ("DH_MAX", 1),       # m, the estimate's horizontal distance from HOME must stay inside
    ("DZ_MIN", 1), ("DZ_MAX", 1),       # m, ... its height above HOME inside this
    ("FZ", 3),         # m, (x, y, r): ... and its horizontal distance from (x, y) at most r (the fence zones)
    ("LANDED", 1),     # the plant's landed flag at the last tick (a change stops the run)
    ("TD_N", 1), ("SN_N", 1), ("DITCHED", 1),   # the event registers at the last tick (a change stops it)
    ("TIP", 1),        # rad, a tilt on the ground beyond this stops the run (inf: not watched)
    ("WHY", 1),        # out: which bound stopped the run (WATCH_*; 0: none)
    ("ROWS_ON", 1),    # 1: write the onboard log's row (autopilot.logrow) at each boundary passed
    ("ROWS_N", 1),     # out: rows written since the vehicle set it to 0
    ("ATT_ERR", 1),    # rad, an attitude error (desired against estimated thrust axis) beyond this stops the run
    ("SR", 4),         # m, (x, y, z, r): the estimate within r of (x, y, z) (SMART_RTL's last point; inf: off)
    ("LAND", 1),       # 1: a landing descends at each boundary passed (autopilot.landing.land_step)
    ("LAND_ARG", 6),   # its inputs: LAND_ALT_LOW, v_high, v_low, has_xy, x, y
    ("ENV", 4),        # a velocity target's envelope (mission.bounds.envelope): on (1/0), z_lo, z_hi, r_max
    ("TKO", 3),        # a take-off: on (1/0), the target's and the vehicle's tolerances (m) of its completion
)
NW_EPS_T = 1e-9        # s: a timer at T is due from t + NW_EPS_T >= T on (the flight recorder's sampling too)
NW_MARGIN = 1e-9       # relative: a bound of the watch stops this much short of its rule's threshold
# NW.WHY: which bound of the navigation watch stopped a watched run
WATCH_DUE, WATCH_VOLTS, WATCH_CHARGE, WATCH_FENCE, WATCH_LANDED, WATCH_EVENTS, WATCH_TIP = 1, 2, 3, 4, 5, 6, 7
WATCH_ATTITUDE, WATCH_PATH, WATCH_ENVELOPE, WATCH_TAKEOFF = 8, 9, 10, 11
WATCH_MAX_PERIODS = 50    # navigation periods in one watched call at most (1 s: bounds the noise drawn ahead)


# ---- the kernels --------------------------------------------------------------------------------

@kernel
def _watch_broken(W, t, x, aux, est, out, sh):
    """0 if the state at a navigation boundary (``t``, plant state ``x``, the plant's outputs ``aux``
    there, the estimate ``est`` of the tick before, the controller's output ``out`` and the target
    shaper ``sh``) is inside the navigation watch ``W`` (:data:`NW`), else the WATCH_* code of the
    bound it left."""
    v = aux[Lx.AUX.VBUS]
    for o in (NW.V_LOW, NW.V_CRT):
        thr = W[o]
        below = 1.0 if (thr > 0.0 and v < thr) else 0.0
        if below != W[o + 1]:
            return WATCH_VOLTS
    if x[Lx.X.CHG] > W[NW.CHG_MAX]:
        return WATCH_CHARGE
    dx_, dy_ = est[E.POS] - W[NW.HOME], est[E.POS + 1] - W[NW.HOME + 1]
    dh = np.sqrt(dx_ * dx_ + dy_ * dy_)
    dz = est[E.POS + 2] - W[NW.HOME + 2]
    if dh > W[NW.DH_MAX] or dh < W[NW.DH_MIN] or dz > W[NW.DZ_MAX] or dz < W[NW.DZ_MIN]:
        return WATCH_FENCE
    fx, fy = est[E.POS] - W[NW.FZ], est[E.POS + 1] - W[NW.FZ + 1]
    if fx * fx + fy * fy > W[NW.FZ + 2] * W[NW.FZ + 2]:
        return WATCH_FENCE
    if W[NW.ENV] != 0.0:                 # the target (and where a landing's step may lift it) inside
        z_lo, z_hi, r_max = W[NW.ENV + 1], W[NW.ENV + 2], W[NW.ENV + 3]
        tz = sh[SH.POS + 2]
        if (not (z_lo < tz < z_hi) or est[E.POS + 2] - LAND_TARGET_LEAD >= z_hi
                or sh[SH.POS] * sh[SH.POS] + sh[SH.POS + 1] * sh[SH.POS + 1] >= r_max * r_max):
            return WATCH_ENVELOPE
    if W[NW.TKO] != 0.0:                 # the take-off completes here (autopilot.flight's test)
        gz, tol, vtol = sh[SH.GOAL + 2], W[NW.TKO + 1], W[NW.TKO + 2]
        if abs(sh[SH.POS + 2] - gz) < tol and abs(sh[SH.REF + 2] - gz) < tol and abs(est[E.POS + 2] - gz) < vtol:
            return WATCH_TAKEOFF
    r = W[NW.SR + 3]
    if r < np.inf:
        sx, sy, sz = est[E.POS] - W[NW.SR], est[E.POS + 1] - W[NW.SR + 1], est[E.POS + 2] - W[NW.SR + 2]
        if sx * sx + sy * sy + sz * sz >= r * r:
            return WATCH_PATH
    landed = 1.0 if x[Lx.X.LANDED] > 0.5 else 0.0
    if landed != W[NW.LANDED]:
        return WATCH_LANDED
    if (aux[Lx.AUX.TD_N] != W[NW.TD_N] or aux[Lx.AUX.SN_N] != W[NW.SN_N]
            or (1.0 if aux[Lx.AUX.DITCHED] > 0.5 else 0.0) != W[NW.DITCHED]):
        return WATCH_EVENTS
    if landed != 0.0 or aux[Lx.AUX.LEGLOAD] > 0.0:
        r22 = np.cos(x[Lx.X.EUL + 1]) * np.cos(x[Lx.X.EUL])
        if np.arccos(max(-1.0, min(1.0, r22))) > W[NW.TIP]:
            return WATCH_TIP
    if W[NW.ATT_ERR] < np.inf:           # the crash check: the desired and the estimated thrust axes
        fd, td, fe, te = out[OUT.ATT_D], out[OUT.ATT_D + 1], est[E.EUL], est[E.EUL + 1]
        dot = (np.sin(td) * np.cos(fd) * np.sin(te) * np.cos(fe) + np.sin(fd) * np.sin(fe)
               + np.cos(td) * np.cos(fd) * np.cos(te) * np.cos(fe))
        if np.arccos(max(-1.0, min(1.0, dot))) > W[NW.ATT_ERR]:
            return WATCH_ATTITUDE
    if t + NW_EPS_T >= W[NW.T_DUE]:      # (last: a stop for a timer alone is inside every bound)
        return WATCH_DUE
    return 0


@kernel
def _outputs_at(t, x, V, p, env, water, NZ, k0, nz_ts, dx, aux, xo, auxo):
    """The plant's outputs at a navigation boundary (time ``t``, state ``x``) into ``aux``, as the
    navigation tick's :meth:`physics.Plant.outputs` evaluates them; the state and outputs copied to
    ``xo``, ``auxo``."""
    derivatives(t, x, V, p, env, water, held_noise(t, NZ, k0, nz_ts), dx, aux)
    for j in range(Lx.X.SIZE):
        xo[j] = x[j]
    for j in range(aux.shape[0]):
        auxo[j] = aux[j]


@kernel
def watched_ticks(i0, k, W, L, T, sh, xs, auxs, rows):
    """:func:`ticks` ``i0`` .. ``k - 1`` over whole navigation periods of ``W[NW.PERIOD]`` ticks (tick 0
    starts one, just after the vehicle's navigation tick), watched: at each later period boundary the
    plant's outputs are evaluated there (as the navigation tick's :meth:`physics.Plant.outputs` would;
    the state and outputs go to ``xs``, ``auxs``, the time to ``io[IO.NAV_T]``) and the run stops
    before the boundary's tick (``io[IO.DONE]``, ``W[NW.WHY]``) once the state has left the watch's
    bounds (:func:`_watch_broken`), for the vehicle's navigation tick to run there. Stops for a
    controller's preparation as :func:`ticks` does (and resumes past the boundary's check). With
    ``W[NW.ROWS_ON]`` each boundary passed writes the onboard log's row into ``rows`` (at
    ``W[NW.ROWS_N]``, counted up; as the navigation tick would there, :mod:`autopilot.logrow`)."""
    cmd, sp, est, x, V, io, out, _u0, _xb, dx, aux = L
    Ss, _Gs, kinds, _sn, _Q, _N, p, env, water, NZ, k0, nz_ts, _noisy, _pdt, _n, _cdt = T
    nd = int(W[NW.PERIOD])
    W[NW.WHY] = 0.0
    i = i0
    while i < k:
        if i > 0 and i % nd == 0 and io[IO.PHASE] == 0.0:
            t = io[IO.T]
            _outputs_at(t, x, V, p, env, water, NZ, k0, nz_ts, dx, aux, xs, auxs)
            io[IO.NAV_T] = t
            why = _watch_broken(W, t, x, aux, est, out, sh)
            if why != 0:
                W[NW.WHY] = why
                io[IO.DONE] = i
                return
            if W[NW.LAND] != 0.0:        # (as the navigation tick's phase step would, before its row)
                a = NW.LAND_ARG
                land_step(sh, est, range_down(x[Lx.X.POS + 2], aux[Lx.AUX.GROUND], est[E.EUL], est[E.EUL + 1]),
                          W[a], W[a + 1], W[a + 2], W[a + 3], W[a + 4], W[a + 5])
            m = int(W[NW.ROWS_N])
            if W[NW.ROWS_ON] != 0.0 and m < rows.shape[0]:
                a = int(io[IO.ACTIVE])
                write_row(rows, m, t, x, aux, est, out, V, sp, sh, Ss[a], kinds[a], io[IO.MODE], p, env, cmd)
                W[NW.ROWS_N] = m + 1
        j = (i // nd + 1) * nd
        if j > k:
            j = k
        ticks(i, j, L, T, sh)
        if io[IO.NEED_PREP] != 0.0:
            return
        i = j
    io[IO.DONE] = k


# ---- the bounds ---------------------------------------------------------------------------------

class NavigationWatch:
    """The watch vector of one vehicle (``W``, layout :data:`NW`, ``period`` control ticks per
    navigation period) and the bounds each rule puts in it."""

    def __init__(self, period: int):
        self.W = np.zeros(NW.SIZE)
        self.W[NW.PERIOD] = period

    def bounds(self, *, armed: bool, watchable: bool, fs, crash, events, tip_angle: float, landed: bool,
               home, disarm_due: float, timer_due: float, log_rows: bool = False,
               att_err: float = math.inf, pos=(0.0, 0.0, 0.0), path=None, land=None,
               envelope=None, takeoff=None) -> np.ndarray | None:
        """The watch for the periods after a navigation tick, or None when the tick has work at every
        period (``watchable`` False: a phase that steps, a mode's step, a velocity target). ``fs``: the
        :class:`autopilot.failsafe.Failsafes`; ``crash``: the :class:`autopilot.crash.CrashMonitor`
        and the plant's ``events``, ``tip_angle`` (rad); ``disarm_due``: when the auto-disarm falls due
        (s, inf: never); ``timer_due``: another timer's (the radio's; s, inf: none); ``log_rows``: the
        run writes the onboard log's rows at the boundaries it passes (the log records, or the flight
        recorder samples from them: :meth:`autopilot.recorder.FlightRecorder.sample_rows`);
        ``att_err``: the attitude error (rad) past which the crash check counts (inf: it does not);
        ``pos``: the estimate at the tick (ENU m); ``path``: (SMART_RTL's last point, SRTL_ACCURACY)
        while the recorder's samples feed its path (:meth:`autopilot.srtl.SmartRtlPath.sample` adds
        no point closer than that), else None; ``land``: a landing's step's inputs
        (:meth:`autopilot.flight.FlightPhases.land_args`) while it descends, else None; ``envelope``:
        (z_lo, z_hi, r_max) of :func:`mission.bounds.envelope` while a velocity target flies (the
        target must stay strictly inside), else None; ``takeoff``: the take-off's completion tolerances
        (target, vehicle; m) while one climbs, else None."""
        if armed and not watchable:
            return None
        W = self.W
        due = self._failsafes(W, fs, armed, home)
        self._fence(W, fs.geofence, armed, landed, home, pos)
        if not self._crash(W, crash, events, tip_angle):
            return None
        W[NW.LANDED] = 1.0 if landed else 0.0
        W[NW.T_DUE] = min(due, disarm_due, timer_due)
        W[NW.ROWS_ON], W[NW.ROWS_N] = (1.0 if log_rows else 0.0), 0.0
        W[NW.ATT_ERR] = att_err * (1.0 - NW_MARGIN) if armed and not landed else math.inf
        if takeoff is None:
            W[NW.TKO] = 0.0
        else:                               # (a little wider: a stop for nothing costs a tick)
            W[NW.TKO:NW.TKO + 3] = (1.0, takeoff[0] * (1.0 + 1e-6), takeoff[1] * (1.0 + 1e-6))
        W[NW.LAND] = 0.0 if land is None else 1.0
        if land is not None:
            W[NW.LAND_ARG:NW.LAND_ARG + 6] = land
        if envelope is None:
            W[NW.ENV] = 0.0
        else:
            lo, hi, r = envelope
            W[NW.ENV:NW.ENV + 4] = (1.0, lo + NW_MARGIN * max(1.0, abs(lo)), hi - NW_MARGIN * max(1.0, abs(hi)),
                                    r * (1.0 - NW_MARGIN))
        if path is None:
            W[NW.SR:NW.SR + 4] = (0.0, 0.0, 0.0, math.inf)
        else:
            (px, py, pz), acc = path
            W[NW.SR:NW.SR + 4] = (px, py, pz, acc * (1.0 - NW_MARGIN))
        return W

    @staticmethod
    def _failsafes(W, fs, armed: bool, home) -> float:
        """The battery failsafe's bounds: where ``fs.battery`` would change nothing at a later navigation
        tick (the voltage on the same side of each threshold, the charge below the next capacity limit;
        the fence's are :meth:`_fence`'s); returns the time (s) at which a battery timer would trip
        (inf: none)."""
        si = fs.params.si
        W[NW.V_LOW], W[NW.V_LOW_BELOW] = si("BATT_LOW_VOLT"), 0.0 if fs.low_since is None else 1.0
        W[NW.V_CRT], W[NW.V_CRT_BELOW] = si("BATT_CRT_VOLT"), 0.0 if fs.crt_since is None else 1.0
        due = math.inf
        chg_max = math.inf
        if fs.level < 2:
            timer = si("BATT_LOW_TIMER")
            if timer > 0:
                if fs.crt_since is not None:
                    due = fs.crt_since + timer
                if fs.low_since is not None and fs.level < 1:
                    due = min(due, fs.low_since + timer)
            cap = si("BATT_CAPACITY")
            for c, level in ((si("BATT_CRT_MAH"), 2), (si("BATT_LOW_MAH"), 1)):
                if c > 0 and fs.level < level:
                    chg_max = min(chg_max, cap - c - NW_MARGIN * max(1.0, cap))
        W[NW.CHG_MAX] = chg_max
        W[NW.HOME:NW.HOME + 3] = home
        return due

    @staticmethod
    def _fence(W, g, armed: bool, landed: bool, home, pos) -> None:
        """The geofence's bounds (:meth:`autopilot.fence.Fence.check`, which the tick just ran): the
        height above home on the same side of every active altitude limit (and of its backup fence once
        breached, and below the floor's auto-enable height while it waits), the distance from home on
        the same side of the circle's (less the canister's reach), and the estimate within the zones'
        clearance of where it is."""
        W[NW.DH_MIN], W[NW.DH_MAX], W[NW.DZ_MIN], W[NW.DZ_MAX] = -math.inf, math.inf, -math.inf, math.inf
        W[NW.FZ:NW.FZ + 3] = (0.0, 0.0, math.inf)
        si = g.params.si
        cfg, auto = g.configured, int(g.params["FENCE_AUTOENABLE"])
        if (not g.enabled and not auto and not cfg & F.ALT_MIN) or not cfg:
            return

        def eps(v):
            return NW_MARGIN * max(1.0, abs(v))
        lo, hi = -math.inf, math.inf                  # the height above home
        act, br = g.active, g.breached
        landing = landed or not armed                 # (in a LAND phase the floor's bound stays: a stop
                                                      #  for nothing at worst)
        if act & F.ALT_MAX:
            top = si("FENCE_ALT_MAX")
            if br & F.ALT_MAX:
                lo = max(lo, top + eps(top))
                hi = min(hi, g.backup[F.ALT_MAX] - eps(g.backup[F.ALT_MAX]))
            else:
                hi = min(hi, top - eps(top))
        floor = si("FENCE_ALT_MIN")
        if act & F.ALT_MIN:
            if br & F.ALT_MIN:
                hi = min(hi, floor - eps(floor))
                lo = max(lo, -g.backup[F.ALT_MIN] + eps(g.backup[F.ALT_MIN]))
            else:
                lo = max(lo, floor + eps(floor))
        elif (cfg & F.ALT_MIN and g.auto_mask & F.ALT_MIN and not landing
              and (int(g.params["FENCE_ENABLE"]) or auto not in (F.AUTO_OFF, F.AUTO_TAKEOFF))):
            up = floor + si("FENCE_MARGIN")               # where the floor enables itself
            hi = min(hi, up - eps(up))
        W[NW.DZ_MIN], W[NW.DZ_MAX] = lo, hi
        if act & F.CIRCLE:
            r = si("FENCE_RADIUS") - g.reach
            if br & F.CIRCLE:
                W[NW.DH_MIN] = r + eps(r)
                W[NW.DH_MAX] = g.backup[F.CIRCLE] - eps(g.backup[F.CIRCLE])
            else:
                W[NW.DH_MAX] = r - eps(r)
        if act & F.POLYGON:
            c = g.clearance
            W[NW.FZ:NW.FZ + 3] = (float(pos[0]), float(pos[1]), c - eps(c))

    @staticmethod
    def _crash(W, crash, events, tip_angle: float) -> bool:
        """The crash checks' bounds: the event registers as ``crash.check`` last saw them (any change
        stops the run) and, until a crash, the tip angle (rad); False while a touchdown waits to be
        reported at the next tick (the tick has work)."""
        if crash.pending_touchdown is not None:
            return False
        W[NW.TD_N], W[NW.SN_N] = events.touchdowns, events.snatches
        W[NW.DITCHED] = 1.0 if events.ditched else 0.0
        W[NW.TIP] = tip_angle * (1.0 - NW_MARGIN) if crash.crashed == "" else math.inf
        return True
