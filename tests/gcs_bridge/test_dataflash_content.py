"""What the onboard log's fields hold (gcs_bridge.dataflash.content), against the vehicle's own rows: a
flight is logged to a real file, read back with pymavlink's DFReader, and each message checked, field by
field, against the row of its instant through formulas written out here (ArduPilot's frames: NED, FRD,
roll = phi, pitch = -theta, heading from North; its units: deg, cm/s where the format says so, mAh,
Wh), and against the plant's own outputs for the canister (physics.plant.Outputs); the rates are
ArduCopter's defaults and LOG_BITMASK switches messages off and to their fast rates."""
from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink import DFReader

from autopilot.interface import PositionTarget
from autopilot.layout import E, ESO, OUT, SADRC, SLQR
from autopilot.logrow import LR
from autopilot.modes import Mode
from autopilot.onboard_log import OnboardLog
from autopilot.sitl import build_vehicle
from gcs_bridge import convert as C
from gcs_bridge.dataflash.writer import DataflashLog
from physics import layout as Lx
from physics.drive import ocv
from physics.plant import Outputs

X, AUX = Lx.X, Lx.AUX


class Tee(DataflashLog):
    """The real writer, keeping a copy of every row it is handed."""

    def __init__(self, *a, **kw):
        super().__init__(*a, **kw)
        self.rows = []

    def write(self, items):
        self.rows += [it[1] for it in items if it[0] == "rows"]
        super().write(items)


def _fly(tmp_path, controller="adrc", **params):
    v = build_vehicle(controller=controller, seed=2)
    for k, x in params.items():
        v.params.set(k, x, persist=False)
    sink = Tee(tmp_path / "logs")
    v.onboard_log = OnboardLog(v, sink)
    v.advance(1.0)
    assert v.set_mode(Mode.GUIDED).ok and v.arm().ok and v.takeoff(4.0).ok
    v.advance(7.0)
    h = v.home
    assert v.set_position_target(PositionTarget(pos_enu=(h[0] + 4.0, h[1] - 3.0, h[2] + 4.0))).ok
    v.advance(6.0)
    v.onboard_log.close()
    sink.shutdown()
    assert sink.failure is None
    rows = np.concatenate(sink.rows)
    r = DFReader.DFReader_binary(str(tmp_path / "logs" / "00000001.BIN"))
    log: dict = {}
    while True:
        m = r.recv_msg()
        if m is None:
            break
        log.setdefault(m.get_type(), []).append(m)
    return v, {round(t * 1e6): row for t, row in zip(rows[:, LR.T], rows)}, log


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    return _fly(tmp_path_factory.mktemp("adrc"))


def _f32(x):
    return pytest.approx(float(np.float32(x)), rel=1e-6, abs=1e-6)


def _rows_of(log, name, rows):
    out = [(m, rows[m.TimeUS]) for m in log[name]]
    assert len(out) > 20, name
    return out


def _heading(psi):
    return math.degrees((math.pi / 2.0 - psi) % (2.0 * math.pi))


def test_attitude_rates_and_the_controllers_outputs_are_arducopters_frames_and_units(flight):
    v, rows, log = flight
    for m, r in _rows_of(log, "ATT", rows):
        phi, theta, psi = r[LR.E + E.EUL:LR.E + E.EUL + 3]
        assert (m.Roll, m.Pitch) == (_f32(math.degrees(phi)), _f32(-math.degrees(theta)))
        assert m.Yaw == pytest.approx(_heading(psi), abs=1e-3) and m.AEKF == 3
        if r[LR.MODE] == 2:
            dphi, dtheta, dpsi = r[LR.OUT + OUT.ATT_D:LR.OUT + OUT.ATT_D + 3]
            assert (m.DesRoll, m.DesPitch) == (_f32(math.degrees(dphi)), _f32(-math.degrees(dtheta)))
            assert m.DesYaw == pytest.approx(_heading(dpsi), abs=1e-3)
    for m, r in _rows_of(log, "RATE", rows):
        p, q, rr = r[LR.E + E.OMG:LR.E + E.OMG + 3]
        assert (m.R, m.P, m.Y) == (_f32(math.degrees(p)), _f32(-math.degrees(q)), _f32(-math.degrees(rr)))
        if r[LR.MODE] == 2:
            x2d = r[LR.CS + SADRC.X2D:LR.CS + SADRC.X2D + 3]
            assert (m.RDes, m.PDes, m.YDes) == (_f32(math.degrees(x2d[0])), _f32(-math.degrees(x2d[1])),
                                                _f32(-math.degrees(x2d[2])))
            u = r[LR.OUT + OUT.U + 1:LR.OUT + OUT.U + 4]
            assert (m.ROut, m.POut, m.YOut) == (_f32(u[0]), _f32(-u[1]), _f32(-u[2]))
        assert m.A == _f32(100.0 * r[LR.ACC + 2]) and math.isnan(m.ADes)     # cm/s/s, up
    for m, r in _rows_of(log, "ADRC", rows):
        eso = [LR.CS + SADRC.ESO + k * ESO.SIZE for k in range(4)]
        assert (m.R2, m.P2, m.Y2, m.Z2) == (_f32(r[eso[0] + ESO.X2]), _f32(-r[eso[1] + ESO.X2]),
                                            _f32(-r[eso[2] + ESO.X2]), _f32(r[eso[3] + ESO.X2]))
        assert (m.R3, m.Z3, m.ZD) == (_f32(r[eso[0] + ESO.X3]), _f32(r[eso[3] + ESO.X3]),
                                      _f32(r[LR.CS + SADRC.X2D + 3]))
    assert "LQRI" not in log and "PIDI" not in log       # (the other controllers' internals: not flying)


def test_positions_velocities_and_the_position_controller_are_ned_from_the_origin(flight):
    v, rows, log = flight
    home_z = v.home[2]
    for name, i in (("PSCN", 1), ("PSCE", 0), ("PSCD", 2)):
        sign = -1.0 if name == "PSCD" else 1.0
        ax = name[-1]
        for m, r in _rows_of(log, name, rows):
            assert getattr(m, f"P{ax}") == _f32(sign * r[LR.E + E.POS + i])
            assert getattr(m, f"TP{ax}") == _f32(sign * r[LR.REF + i])
            assert getattr(m, f"V{ax}") == _f32(sign * r[LR.E + E.VEL + i])
            assert getattr(m, f"TV{ax}") == _f32(sign * r[LR.REF_VEL + i])
            assert getattr(m, f"DV{ax}") == _f32(sign * r[LR.TGT_VEL + i])
    for m, r in _rows_of(log, "XKF1", rows):
        assert (m.PN, m.PE, m.PD) == (_f32(r[LR.E + E.POS + 1]), _f32(r[LR.E + E.POS]), _f32(-r[LR.E + E.POS + 2]))
        assert (m.VD, m.dPD) == (_f32(-r[LR.E + E.VEL + 2]), _f32(-r[LR.E + E.VEL + 2]))
        assert m.Roll == pytest.approx(math.degrees(r[LR.E + E.EUL]), abs=0.006)        # (centidegrees)
        assert m.OH == pytest.approx(v.origin.alt0, abs=0.006)
    for m, r in _rows_of(log, "POS", rows):
        lat, lon, alt = v.origin.to_geodetic(*r[LR.E + E.POS:LR.E + E.POS + 3])
        assert m.Lat == pytest.approx(lat, abs=1e-7) and m.Lng == pytest.approx(lon, abs=1e-7)
        assert m.RelHomeAlt == _f32(r[LR.E + E.POS + 2] - home_z) and m.Alt == _f32(alt)
    for m, r in _rows_of(log, "CTUN", rows):
        assert m.Alt == _f32(r[LR.E + E.POS + 2] - home_z) and m.DAlt == _f32(r[LR.REF + 2] - home_z)
        assert m.CRt == round(100.0 * r[LR.E + E.VEL + 2])     # cm/s (format h, multiplier 0.01)
    for m, r in _rows_of(log, "GPS", rows):
        assert m.Spd == _f32(math.hypot(r[LR.E + E.VEL], r[LR.E + E.VEL + 1])) and m.Status == 3
        assert m.VZ == _f32(-r[LR.E + E.VEL + 2]) and m.GWk == 0      # (no epoch given here)


def test_the_inertial_sensors_battery_and_motors(flight):
    v, rows, log = flight
    pp = v.plant_params
    for m, r in _rows_of(log, "IMU", rows):
        p, q, rr = r[LR.E + E.OMG:LR.E + E.OMG + 3]
        f = r[LR.AUX + AUX.SF:LR.AUX + AUX.SF + 3]
        assert (m.GyrX, m.GyrY, m.GyrZ) == (_f32(p), _f32(-q), _f32(-rr))
        assert (m.AccX, m.AccY, m.AccZ) == (_f32(f[0]), _f32(-f[1]), _f32(-f[2]))
        assert m.GHz == int(v.params["SCHED_LOOP_RATE"])
    for m, r in _rows_of(log, "BAT", rows):
        assert m.Volt == _f32(r[LR.AUX + AUX.VBUS]) and m.Curr == _f32(r[LR.AUX + AUX.IBAT])
        assert m.CurrTot == _f32(r[LR.X + X.CHG] / 3.6) and m.EnrgTot == _f32(r[LR.X + X.NRG] / 3600.0)   # mAh, Wh
    for m, r in _rows_of(log, "MOTB", rows):
        assert m.BatVolt == _f32(r[LR.AUX + AUX.VBUS] / ocv(1.0, pp.battery_cells))
    for m, r in _rows_of(log, "RCOU", rows):
        armed = r[LR.MODE] > 0
        mv = r[LR.AUX + AUX.VM:LR.AUX + AUX.VM + 4] if armed else np.zeros(4)
        want = C.servo_outputs(list(mv), r[LR.AUX + AUX.VBUS], 1000, 2000, channels=14)
        assert [getattr(m, f"C{i}") for i in range(1, 15)] == want


def test_the_slung_load_and_the_current_are_the_plants(flight):
    v, rows, log = flight
    pl = v.loop.plant
    taut = 0
    for m, r in _rows_of(log, "SLNG", rows):
        o = Outputs(r[LR.T], r[LR.X:LR.X + X.SIZE].copy(), r[LR.AUX:LR.AUX + AUX.SIZE].copy(), pl)
        assert m.Tens == _f32(o.tension) and m.Sw == _f32(math.degrees(o.cable_angle))
        assert (m.PN, m.PE, m.PD) == (_f32(o.load_pos[1] - r[LR.E + E.POS + 1]), _f32(o.load_pos[0] - r[LR.E + E.POS]),
                                      _f32(-(o.load_pos[2] - r[LR.E + E.POS + 2])))
        assert m.Fill == _f32(o.fill_ml / 1000.0) and m.Sub == _f32(o.submerged_fraction) and m.Taut == int(o.taut)
        taut += m.Taut
    assert taut > 20
    for m, r in _rows_of(log, "WCUR", rows):
        cur = Outputs(r[LR.T], r[LR.X:LR.X + X.SIZE].copy(), r[LR.AUX:LR.AUX + AUX.SIZE].copy(), pl).current
        assert (m.VN, m.VE, m.VD) == (_f32(cur[1]), _f32(cur[0]), _f32(-cur[2]))
        assert m.RVN == _f32(r[LR.X + X.LVEL + 1] - cur[1])


def test_rates_are_arducopters_defaults(flight):
    v, rows, log = flight
    span = (log["ATT"][-1].TimeUS - log["ATT"][0].TimeUS) / 1e6
    for name in ("ATT", "RATE", "CTUN", "PSCN", "PSCE", "PSCD", "POS", "XKF1", "BARO", "BAT", "MOTB", "RCIN", "RCOU",
                 "SLNG", "WCUR", "ADRC"):
        assert len(log[name]) == pytest.approx(10 * span, abs=2), name
    assert len(log["IMU"]) == pytest.approx(25 * span, abs=4) and len(log["GPS"]) == pytest.approx(5 * span, abs=2)
    t = [m.TimeUS for m in log["ATT"]]
    assert all(b - a == 100_000 for a, b in zip(t[1:], t[2:]))    # on the 0.1 s grid after the first


@pytest.mark.parametrize("controller,name,field", [("lqr", "LQRI", ("IX", SLQR.IX)), ("pid", "PIDI", None)])
def test_the_other_controllers_internals(tmp_path, controller, name, field):
    v, rows, log = _fly(tmp_path, controller)
    assert name in log and "ADRC" not in log
    if field:
        for m, r in _rows_of(log, name, rows):
            assert getattr(m, field[0]) == _f32(r[LR.CS + field[1]])


def test_log_bitmask_switches_messages_off_and_to_their_fast_rates(tmp_path):
    fast = (1 << 0) | (1 << 18) | (1 << 2)                    # ATTITUDE_FAST, IMU_FAST, GPS only
    v, rows, log = _fly(tmp_path, LOG_BITMASK=fast)
    span = (log["ATT"][-1].TimeUS - log["ATT"][0].TimeUS) / 1e6
    assert len(log["ATT"]) == pytest.approx(50 * span, abs=2)     # the navigation rate
    assert len(log["IMU"]) == pytest.approx(50 * span, abs=2) and len(log["POS"]) == pytest.approx(25 * span, abs=2)
    for off in ("CTUN", "PSCN", "BAT", "RCOU", "RCIN", "MOTB", "BARO", "ADRC"):
        assert off not in log, off
    assert "SLNG" in log and "XKF1" in log                    # (no bit: written whenever a log is open)


def test_rcin_is_what_each_channel_reads_as_the_pilots_sticks_move(tmp_path):
    """RCIN (ArduPilot's C1..C14, us) logs what each channel reads at the row's instant, watched periods
    included: SITL's idle receiver, then a GCS's overrides (the throttle up for a pilot's take-off, then
    the roll stick), as RC_CHANNELS reports them."""
    v = build_vehicle(controller="pid", seed=2)
    sink = Tee(tmp_path / "logs")
    v.onboard_log = OnboardLog(v, sink)
    v.advance(1.0)
    assert v.arm().ok                                          # LOITER, no pilot: the receiver's channels
    v.advance(1.0)
    assert v.rc_override({1: 1500e-6, 2: 1500e-6, 3: 1800e-6, 4: 1500e-6}).ok
    v.advance(3.0)
    assert v.rc_override({1: 1700e-6, 3: 1500e-6}).ok
    v.advance(2.0)
    v.onboard_log.close()
    sink.shutdown()
    assert sink.failure is None
    rows = {round(r[LR.T] * 1e6): r for r in np.concatenate(sink.rows)}
    r = DFReader.DFReader_binary(str(tmp_path / "logs" / "00000001.BIN"))
    rcin = []
    while (m := r.recv_msg()) is not None:
        if m.get_type() == "RCIN":
            rcin.append(m)
    chans = [tuple(getattr(m, f"C{i}") for i in range(1, 15)) for m in rcin]
    idle = (1500, 1500, 1000, 1500, 1800, 1000, 1000, 1800) + (0,) * 6
    assert chans[0] == idle and (1500, 1500, 1800, 1500) + idle[4:] in chans
    assert chans[-1] == (1700, 1500, 1500, 1500) + idle[4:]
    for m, c in zip(rcin, chans):
        assert c == tuple(round(x * 1e6) for x in rows[m.TimeUS][LR.RC:LR.RC + 14])
