"""The DataFlash format (gcs_bridge.dataflash.format, .messages): what pymavlink's DFReader (MAVExplorer,
mavlogdump) reads back from what we write, units and multipliers included; the bulk packer is byte for
byte the one-message packer; the message table is well formed and generates docs/logs.md."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from pymavlink import DFReader

from gcs_bridge.dataflash import format as F
from gcs_bridge.dataflash.messages import BY_NAME, MESSAGES, markdown

ROOT = Path(__file__).resolve().parents[2]


def _read(path) -> list:
    r = DFReader.DFReader_binary(str(path))
    out = []
    while True:
        m = r.recv_msg()
        if m is None:
            return out
        out.append(m)


def _header() -> bytes:
    return F.header(MESSAGES, BY_NAME["UNIT"], BY_NAME["MULT"], BY_NAME["FMTU"])


def test_every_message_type_is_described_and_dfreader_reads_units_and_multipliers(tmp_path):
    att, bat, gps = BY_NAME["ATT"], BY_NAME["BAT"], BY_NAME["GPS"]
    body = (att.pack(1.5, 1.0, 2.0, -3.0, -4.0, 350.0, 351.0, 3)
            + bat.pack(1.6, 0, 12.3, 12.4, 5.5, 3.6 * 250.0, 3600.0 * 2.5, 20.0, 0.05)
            + gps.pack(1.7, 0, 3, 123.456, 2300, 10, 1.21, 51.5073, -0.1657, 32.5, 2.0, 90.0, -0.5, 0.0, 1))
    p = tmp_path / "x.BIN"
    p.write_bytes(_header() + body)
    msgs = _read(p)
    names = {m.get_type() for m in msgs}
    assert {"FMT", "UNIT", "MULT", "FMTU", "ATT", "BAT", "GPS"} <= names
    fmts = [m for m in msgs if m.get_type() == "FMT"]
    assert {m.Name for m in fmts} == {m.name for m in MESSAGES}       # every type of the table described
    a = next(m for m in msgs if m.get_type() == "ATT")
    assert a.TimeUS == 1_500_000 and a.Roll == pytest.approx(2.0) and a.Yaw == pytest.approx(351.0)
    assert a.fmt.get_unit("Roll") == "deg" and a.fmt.get_unit("TimeUS") == "µs"   # (s x 1e-6, as DFReader names it)
    b = next(m for m in msgs if m.get_type() == "BAT")
    # stored as ArduPilot does: charge in mAh (A.s x 1/3.6), energy in Wh (J / 3600)
    assert b.CurrTot == pytest.approx(250.0) and b.EnrgTot == pytest.approx(2.5) and b.Temp == pytest.approx(20.0)
    g = next(m for m in msgs if m.get_type() == "GPS")
    assert g.Lat == pytest.approx(51.5073, abs=1e-7) and g.Lng == pytest.approx(-0.1657, abs=1e-7)
    assert g.Alt == pytest.approx(32.5) and g.HDop == pytest.approx(1.21) and g.GMS == 123456


def test_the_bulk_packer_makes_the_same_bytes_as_one_message_at_a_time():
    names = [m.name for m in MESSAGES if all(f.fmt not in F.STRING_CHARS for f in m.fields)]
    types = [BY_NAME[n] for n in names]
    rp = F.RowPacker(types)
    rng = np.random.default_rng(3)
    vals = rng.random((12, rp.width)) * 3e5 - 1e5
    vals[0, 3] = math.nan
    vals[1] = np.round(vals[1]) + 0.5            # halves round away from zero in both
    vals[2], vals[3], vals[4] = 1e30, -1e30, math.inf   # clamped / not finite
    vals[5] = -np.round(vals[5]) - 0.5
    got = rp.pack(vals).reshape(len(vals), rp.record)
    for i, row in enumerate(vals):
        want, j = b"", 0
        for m in types:
            want += m.pack(*row[j:j + len(m.fields)])
            j += len(m.fields)
        assert got[i].tobytes() == want, f"row {i}"


def test_integers_are_rounded_clamped_and_not_finite_is_zero():
    m = F.MessageType(7, "TST", (F.Field("A", "b"), F.Field("B", "H"), F.Field("C", "c", "d", "B"),
                                 F.Field("D", "Q", "s", "F")))
    raw = m.pack(300.0, -5.0, 1.236, math.nan)[3:]
    a, b, c, d = np.frombuffer(raw[:1], "i1")[0], np.frombuffer(raw[1:3], "<u2")[0], \
        np.frombuffer(raw[3:5], "<i2")[0], np.frombuffer(raw[5:], "<u8")[0]
    assert (a, b, c, d) == (127, 0, 124, 0)      # clamped, clamped, 1.236 deg -> 124 cdeg (x100, rounded), NaN -> 0


@pytest.mark.parametrize("bad", [
    dict(name="TOOLONG"), dict(fields=(F.Field("A", "x"),)), dict(fields=(F.Field("A", "f", "@"),)),
    dict(fields=(F.Field("A", "f"), F.Field("A", "f"))), dict(type=255)])
def test_a_malformed_definition_is_refused(bad):
    kw = dict(type=9, name="OK", fields=(F.Field("A", "f"),))
    kw.update(bad)
    with pytest.raises(ValueError):
        F.MessageType(**kw)


def test_the_table_is_well_formed():
    types = [m.type for m in MESSAGES]
    assert len(set(types)) == len(types) and BY_NAME["FMT"].type == 128
    assert len({m.name for m in MESSAGES}) == len(MESSAGES)
    for m in MESSAGES:
        assert m.fields and m.doc and all(f.doc for f in m.fields), m.name
        if m.name != "FMT":
            assert m.fields[0].label in ("TimeUS",), m.name
    # ArduPilot's own definitions where we have the message (LogStructure.h and the libraries')
    assert (BY_NAME["ATT"].format, BY_NAME["ATT"].labels) == ("QffffffB", "TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw,AEKF")
    assert BY_NAME["GPS"].format == "QBBIHBcLLeffffB" and BY_NAME["GPS"].units == "s#-s-S-DUmnhnh-"
    assert BY_NAME["XKF1"].format == "QBccCfffffffccce" and BY_NAME["XKF1"].mults == "F-BBB0000000BBBB"
    assert BY_NAME["CTUN"].format == "Qffffffefffhh" and BY_NAME["PSCN"].units == "smmnnnooo"
    assert BY_NAME["IMU"].format == "QBffffffIIfBBHH" and BY_NAME["BAT"].mults == "F-000!/?0"


def test_docs_logs_md_is_generated_from_the_table():
    assert (ROOT / "docs" / "logs.md").read_text(encoding="utf-8") == markdown() + "\n", \
        "regenerate: slung-sitl logs --markdown docs/logs.md"
