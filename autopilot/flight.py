"""The navigation phases the vehicle flies over its target shaper: take-off, hold, fly, land and RTL
(one implementation each, used by the modes, the failsafes and the mission's items).

:class:`Flight` is the present phase (what the mode is doing); :class:`FlightPhases` starts phases and
steps them once per navigation tick with ArduCopter's rules:

- **take-off**: climb vertically to the requested height above home; complete within 0.05 m (target
  and its shaped reference) and 0.3 m (vehicle).
- **land**: descend at ``LAND_SPEED_HIGH`` (0 = ``WPNAV_SPEED_DN``, never slower than ``LAND_SPEED``)
  above ``LAND_ALT_LOW`` (downward rangefinder), ``LAND_SPEED`` below, holding x/y; the vehicle disarms
  after touch-down. As ArduCopter's ``land_run_vertical_control``, ``WPNAV_SPEED_DN`` does not limit
  ``LAND_SPEED`` (the two are independent: a ``LAND_SPEED`` of 2 m/s lands at 2 m/s).
- **RTL**: climb to max(present target altitude, home + ``RTL_ALT``) (``RTL_ALT`` 0: stay at the
  present altitude; a rally point's altitude above home, if higher), return over home or the rally
  point the vehicle chose (:meth:`autopilot.fencing.Fencing.rtl_destination`) at ``RTL_SPEED``
  (0 = ``WPNAV_SPEED``), each leg "reached" when the target and its shaped reference have arrived and
  the vehicle is within ``WPNAV_RADIUS`` of it, loiter ``RTL_LOIT_TIME``, then land there, or, with
  ``RTL_ALT_FINAL`` > 0, descend to that height above home and hover there (ArduCopter's FINAL_DESCENT:
  the RTL ends there, not on the ground).

The target the phases move is the shaper's (``pos``, ``goal``); the controller tracks its input-shaped
reference (``ref``, :mod:`autopilot.navigator`), which follows within one pendulum period: the phase
logic judges both (take-off, RTL legs), the mission judges the vehicle itself.

ENU metres of the local frame, radians, simulation seconds; parameters read in SI (``ParamStore.si``).
``est`` is the vehicle's estimate (``pos``, ``euler``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.heading import Heading
from autopilot.landing import land_step
from autopilot.navigator import TargetShaper
from mission.bounds import ceiling, envelope as envelope_of
from mission.status import Label


class Phase(Label):
    """The navigation phase a mode is flying (:class:`Flight`)."""

    IDLE = "idle"                # landed, motors off or at idle
    TAKEOFF = "takeoff"          # climbing to the take-off altitude
    FLY = "fly"                  # flying to (or holding) the target
    HOLD = "hold"                # holding the target
    LAND = "land"                # descending to land
    RTL_CLIMB = "rtl_climb"      # RTL: climbing to the return altitude
    RTL_RETURN = "rtl_return"    # RTL: flying home
    RTL_LOITER = "rtl_loiter"    # RTL: loitering over home before landing
    RTL_FINAL = "rtl_final"      # RTL: descending to RTL_ALT_FINAL over home, then hovering there


RTL_PHASES = (Phase.RTL_CLIMB, Phase.RTL_RETURN, Phase.RTL_LOITER, Phase.RTL_FINAL)
STILL_PHASES = (Phase.IDLE, Phase.HOLD, Phase.FLY)   # phases :meth:`FlightPhases.step` leaves alone
TAKEOFF_TARGET_TOL = 0.05     # m, the take-off target has reached its altitude
TAKEOFF_VEHICLE_TOL = 0.3     # m, ... and the vehicle is this close to it
RTL_TARGET_TOL = 0.1          # m, an RTL leg's target has arrived (and stopped)
RTL_ALT_MIN = 0.3             # m, the lowest an RTL returns at over home (ArduCopter's RTL_ALT_MIN 30 cm)


@dataclass
class Flight:
    """What the current mode is doing (the navigation phase)."""

    phase: Phase = Phase.IDLE
    t_phase: float = 0.0           # s, when the phase began
    yaw: float | None = None       # rad ENU, held yaw (None: yaw_rate)
    yaw_rate: float | None = None  # rad/s
    takeoff_alt: float = 0.0       # m above home
    land_xy: tuple[float, float] | None = None
    target: str = ""               # GUIDED: the kind of target flown ("position", "velocity", "attitude")
    attitude: tuple[float, float] | None = None   # rad, (roll, pitch) flown with the altitude (GUIDED angle, a pilot's lean)
    t_target: float = 0.0          # s, when the last attitude target came
    thrust: float | None = None    # N, a pilot's throttle as the vertical force (STABILIZE; None: the altitude is flown)
    speeds: tuple | None = None    # the shaper's limits under a pilot (m/s xy, up, down, m/s^2 xy, z); None: the phase's


class FlightPhases:
    """Starts and steps the navigation phases over ``shaper``; ``params`` is the ParamStore, ``say``
    posts a status text. ``flight`` is the present :class:`Flight`; ``heading`` what points the nose
    (:mod:`autopilot.heading`: a CONDITION_YAW turn, a region of interest; None: the yaw is held),
    dropped by every phase started here; ``on_takeoff()`` is called when a take-off completes (the
    fence's FENCE_AUTOENABLE)."""

    def __init__(self, shaper: TargetShaper, params, say):
        self.shaper = shaper
        self.params = params
        self.say = say
        self.flight = Flight()
        self.heading: Heading | None = None
        self.rtl_to: tuple | None = None     # the RTL's destination: (east, north, name); None: home
        self.on_takeoff = lambda: None       # called when a take-off reaches its altitude

    def _yaw(self, est) -> float:
        return self.flight.yaw if self.flight.yaw is not None else float(est.euler[2])

    # -- starting a phase ------------------------------------------------------------------------
    def takeoff(self, est, z: float, alt: float, t: float) -> None:
        """Climb vertically from where the vehicle is to ENU altitude ``z`` (``alt`` above home)."""
        self.heading = None
        self.shaper.reset(est.pos)
        self.shaper.set_goal((est.pos[0], est.pos[1], z))
        self.flight = Flight(Phase.TAKEOFF, t, yaw=float(est.euler[2]), takeoff_alt=alt)

    def hold(self, est, landed: bool, t: float, phase: Phase = Phase.HOLD) -> None:
        """Hold the present target (or, from idle, the estimated position); nothing on the ground."""
        if self.flight.phase in (Phase.IDLE,) and landed:
            return
        self.heading = None
        self.shaper.set_goal(self.shaper.pos if self.flight.phase != Phase.IDLE else est.pos)
        self.flight = Flight(phase, t, yaw=self._yaw(est))

    def land(self, est, landed: bool, t: float, xy=None) -> None:
        """Land over ``xy`` (default: the present target's x/y)."""
        self.heading = None
        if landed and self.flight.phase == Phase.IDLE:
            self.flight = Flight(Phase.LAND, t, yaw=float(est.euler[2]))
            return
        xy = tuple(xy) if xy is not None else (self.shaper.pos[0], self.shaper.pos[1])
        self.flight = Flight(Phase.LAND, t, yaw=self._yaw(est), land_xy=xy)
        self.shaper.set_goal((xy[0], xy[1], self.shaper.pos[2]))

    def attitude(self, est, t: float, roll: float, pitch: float, yaw: float | None, yaw_rate: float | None,
                 climb: float) -> None:
        """GUIDED's angle control: fly ``roll``/``pitch`` (rad), the yaw or yaw rate given (else held)
        and climb at ``climb`` m/s (the vertical target moves; the horizontal follows the vehicle, so that
        the next position target or hold starts where it is)."""
        f = self.flight
        if f.target != "attitude":
            self.heading = None
            self.shaper.reset(est.pos)
            f = self.flight = Flight(Phase.FLY, t, yaw=self._yaw(est), target="attitude")
        f.attitude, f.t_target = (float(roll), float(pitch)), t
        if yaw is not None:
            f.yaw, f.yaw_rate = float(yaw), None
        elif yaw_rate is not None:
            f.yaw, f.yaw_rate = None, float(yaw_rate)
        self.shaper.set_velocity((0.0, 0.0, float(climb)))

    def pilot(self, est, t: float, *, lean=None, thrust: float | None = None, vel_xy=(0.0, 0.0), climb: float = 0.0,
              yaw_rate: float = 0.0, speeds=None) -> None:
        """A pilot's sticks this tick (ArduCopter's ALT_HOLD, STABILIZE, POSHOLD and LOITER runs): the
        ``lean`` (roll, pitch rad) flown with the altitude moving at ``climb`` m/s, or with the vertical
        force ``thrust`` N instead (STABILIZE), the horizontal target following the vehicle; without a
        lean, the horizontal velocity ``vel_xy`` (m/s ENU: LOITER's sticks, or 0 to brake) with the
        climb. The yaw turns at ``yaw_rate`` (rad/s; 0 holds it); ``speeds`` are the shaper's limits
        (m/s horizontal, up, down, m/s^2 horizontal, vertical)."""
        f = self.flight
        if f.target != "pilot":
            self.heading = None
            f = self.flight = Flight(Phase.FLY, t, target="pilot")
        f.attitude = None if lean is None else (float(lean[0]), float(lean[1]))
        f.thrust = None if thrust is None else float(thrust)
        f.yaw, f.yaw_rate = None, float(yaw_rate)
        f.speeds = speeds
        self.shaper.set_velocity((float(vel_xy[0]), float(vel_xy[1]), float(climb)))
        if lean is not None:
            self._attitude_step(est, t)

    def _attitude_step(self, est, t: float) -> None:
        """An attitude flight's tick: the horizontal target follows the vehicle (with a pilot's thrust
        the vertical too); a GUIDED target after GUID_TIMEOUT without a new one levels, holds the
        altitude and the yaw (ArduCopter's angle_control_run)."""
        f, sh = self.flight, self.shaper
        for i in (0, 1, 2) if f.thrust is not None else (0, 1):
            sh.pos[i], sh.vel[i] = float(est.pos[i]), float(est.vel[i])
        if f.target != "attitude":
            return
        if f.attitude != (0.0, 0.0) and t - f.t_target > self.params.si("GUID_TIMEOUT"):
            f.attitude = (0.0, 0.0)
            if f.yaw is None:
                f.yaw, f.yaw_rate = float(est.euler[2]), None
            sh.set_velocity((0.0, 0.0, 0.0))

    def rtl(self, est, landed: bool, t: float, home, dest=None) -> None:
        """Return to ``home`` and land there (on the ground: land at once); ``dest`` = (east, north,
        altitude above home, name): return there instead (a rally point), at least at its altitude."""
        self.heading = None
        self.rtl_to = None if dest is None else (float(dest[0]), float(dest[1]), str(dest[3]))
        if landed:
            self.flight = Flight(Phase.LAND, t, yaw=float(est.euler[2]))
            return
        rtl_alt = max(self.params.si("RTL_ALT"), RTL_ALT_MIN)      # (ArduCopter's: 0 = the current altitude)
        z = max(float(self.shaper.pos[2]), home[2] + rtl_alt)
        if dest is not None:
            z = max(z, home[2] + float(dest[2]))                  # a rally point's altitude
        z = min(z, home[2] + ceiling(self.params))     # never above the envelope (mission.bounds)
        self.shaper.set_goal((self.shaper.pos[0], self.shaper.pos[1], z))
        self.flight = Flight(Phase.RTL_CLIMB, t, yaw=self._yaw(est))

    # -- the navigation tick ---------------------------------------------------------------------
    def step(self, est, landed: bool, t: float, home, range_down) -> None:
        """Advance the present phase; ``range_down()`` is the rangefinder reading (m, nan = none)."""
        f = self.flight
        if f.attitude is not None:
            self._attitude_step(est, t)
        if f.phase == Phase.TAKEOFF:
            goal_z = self.shaper.goal[2]
            if (abs(self.shaper.pos[2] - goal_z) < TAKEOFF_TARGET_TOL and abs(self.shaper.ref[2] - goal_z) < TAKEOFF_TARGET_TOL
                    and abs(est.pos[2] - goal_z) < TAKEOFF_VEHICLE_TOL):
                self.say(f"Takeoff complete at {f.takeoff_alt:.1f} m")
                self.flight = Flight(Phase.HOLD, t, yaw=f.yaw)
                self.on_takeoff()
        elif f.phase == Phase.LAND:
            if not landed:
                self._descend(est, range_down())
        elif f.phase == Phase.RTL_CLIMB:
            if self._leg_done(est):
                to = self.rtl_to or home
                self.shaper.set_goal((to[0], to[1], self.shaper.goal[2]))
                self.flight = Flight(Phase.RTL_RETURN, t, yaw=f.yaw)
        elif f.phase == Phase.RTL_RETURN:
            if self._leg_done(est):
                self.flight = Flight(Phase.RTL_LOITER, t, yaw=f.yaw)
        elif f.phase == Phase.RTL_LOITER:
            if t - f.t_phase >= self.params.si("RTL_LOIT_TIME"):
                final = self.params.si("RTL_ALT_FINAL")
                to = self.rtl_to or (home[0], home[1], "home")
                if final > 0:
                    z = min(home[2] + final, home[2] + ceiling(self.params))
                    self.say(f"RTL: descending to RTL_ALT_FINAL {z - home[2]:.1f} m above home"
                             + (f" over {to[2]}" if self.rtl_to else ""))
                    self.shaper.set_goal((to[0], to[1], z))
                    self.flight = Flight(Phase.RTL_FINAL, t, yaw=f.yaw)
                else:
                    self.say(f"RTL: landing at {to[2]}")
                    self.land(est, landed, t, (to[0], to[1]))
        h = self.heading
        if h is not None:
            g = self.flight
            g.yaw, g.yaw_rate = h.yaw(t, est.pos), None
            if h.done(t):
                self.heading = None

    def _leg_done(self, est) -> bool:
        """An RTL leg is reached: its target and shaped reference have arrived and the vehicle is
        within WPNAV_RADIUS."""
        return (self.shaper.at_goal(RTL_TARGET_TOL)
                and math.dist(est.pos, self.shaper.goal) <= self.params.si("WPNAV_RADIUS"))

    def land_speeds(self) -> tuple[float, float]:
        """(m/s above LAND_ALT_LOW, m/s below it) of a landing, as ArduCopter's
        ``Mode::land_run_vertical_control``: ``LAND_SPEED_HIGH`` (0: ``WPNAV_SPEED_DN``) but "don't speed up
        for landing" (never slower than ``LAND_SPEED``), then ``LAND_SPEED``, neither limited by
        ``WPNAV_SPEED_DN``."""
        p = self.params
        v_low = p.si("LAND_SPEED")
        return max(p.si("LAND_SPEED_HIGH") or p.si("WPNAV_SPEED_DN"), v_low), v_low

    def watched_phase(self, landed: bool, home):
        """What the navigation watch needs of the phase (:mod:`autopilot.watch`): (the landing's step's
        inputs or None, the velocity target's envelope or None, the take-off's tolerances or None), or
        None when the phase has work at every period (a phase that steps, a velocity target, an attitude
        or a heading being flown: those are the vehicle's busy checks)."""
        f, sh = self.flight, self.shaper
        if f.attitude is not None:
            return None
        if f.phase == Phase.TAKEOFF:        # (until the boundary where it completes)
            return (None, None, (TAKEOFF_TARGET_TOL, TAKEOFF_VEHICLE_TOL)) if sh.vel_goal is None else None
        if f.phase == Phase.LAND:           # (its step runs at each boundary: autopilot.landing)
            envelope = envelope_of(home, self.params)
            if landed:
                return None, envelope, None
            land = self.land_args()
            if land[3] and math.hypot(land[4], land[5]) >= envelope[2] * 0.5:
                return None                 # (a landing point far out: its target's pull is not bounded there)
            return land, envelope, None
        if f.phase in STILL_PHASES and sh.vel_goal is None:
            return None, None, None
        return None

    def land_args(self) -> tuple:
        """(LAND_ALT_LOW, v_high, v_low, has_xy, x, y): the landing's step's inputs
        (:func:`autopilot.landing.land_step`), constant while the landing goes on."""
        v_high, v_low = self.land_speeds()
        xy = self.flight.land_xy
        return (self.params.si("LAND_ALT_LOW"), v_high, v_low,
                *((1.0, float(xy[0]), float(xy[1])) if xy else (0.0, 0.0, 0.0)))

    def _descend(self, est, h: float) -> None:
        land_step(self.shaper.vector, est.vector(), h, *self.land_args())

    # -- speeds ----------------------------------------------------------------------------------
    def speeds(self, speed_override: float | None, returning: bool,
               landing: bool = False) -> tuple[float, float, float, float]:
        """The shaper's limits (m/s, m/s, m/s, m/s^2): horizontal, climb, descent, acceleration.
        Horizontal: ``RTL_SPEED`` (0 = ``WPNAV_SPEED``) while ``returning`` (RTL), else the
        override (DO_CHANGE_SPEED, the mission's speed) or ``WPNAV_SPEED``. Descent: ``WPNAV_SPEED_DN``,
        while ``landing`` the landing's own (:meth:`land_speeds`)."""
        p = self.params
        if returning:
            v_xy = p.si("RTL_SPEED") or p.si("WPNAV_SPEED")
        else:
            v_xy = speed_override or p.si("WPNAV_SPEED")
        v_dn = self.land_speeds()[0] if landing else p.si("WPNAV_SPEED_DN")
        return v_xy, p.si("WPNAV_SPEED_UP"), v_dn, p.si("WPNAV_ACCEL")
