"""The parameters QGroundControl's ArduCopter pages read, checked as QGC checks them: the whole list is
downloaded with PARAM_REQUEST_LIST from the real vehicle behind the bridge, every name a page reads
without a ``parameterExists`` guard must be in it (else QGC pops "Parameters are missing from
firmware"), and the pages' own "setup complete" rules, evaluated on the downloaded values, must not
send the user to Vehicle Setup (Frame, Radio, Sensors, Power green).

The names come from QGroundControl's source (repository mavlink/qgroundcontrol; file @ commit read).
A name read through ``getParameterFact(-1, name, false)`` or after ``parameterExists`` is not required
and is not listed; ``r.NAME`` is QGC's "remap for ArduPilot 4.7+": NAME itself for the 4.5 this vehicle
reports. The Copter tuning page reads the gains of ArduCopter's controllers (ATC_*, PSC_*), which this
vehicle does not run: they are not faked (docs/mavlink.md, "QGroundControl's pages").
"""
from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mav

from autopilot.sitl import build_vehicle
from conftest import MemGcs
from gcs_bridge.core import MavlinkCore

RC = range(1, 17)   # the RC channels ArduCopter has (NUM_RC_CHANNELS); QGC's radio page skips those without RCn_MIN

# QGC source file @ commit -> the names it reads unguarded
REQUIRED: dict[str, tuple[str, ...]] = {
    "src/AutoPilotPlugins/APM/APMAirframeComponentSummary.qml@f28c7003": ("FRAME_CLASS",),
    "src/AutoPilotPlugins/APM/APMRadioComponent.cc@0c98d236": (
        "RCMAP_ROLL", "RCMAP_PITCH", "RCMAP_YAW", "RCMAP_THROTTLE"),
    "src/AutoPilotPlugins/APM/APMRadioComponentSummary.qml@04c3ca96": (
        "RCMAP_ROLL", "RCMAP_PITCH", "RCMAP_YAW", "RCMAP_THROTTLE"),
    # _setInternalCalibrationValuesFromParameters: for every channel whose RCn_MIN exists
    "src/AutoPilotPlugins/Common/RadioComponentController.cc@0020f62c": tuple(
        f"RC{n}_{f}" for n in RC for f in ("MIN", "TRIM", "MAX", "REVERSED")),
    "src/AutoPilotPlugins/APM/APMFlightModesComponentSummary.qml@0a460b9b": tuple(f"FLTMODE{i}" for i in range(1, 7)),
    # FLTMODE_CH is read after parameterExists; "r.RC<n>_OPTION" for channels 6..16 (no CH7_OPT in 4.5)
    "src/AutoPilotPlugins/APM/APMFlightModesComponent.qml@ed098b8a": tuple(
        [f"FLTMODE{i}" for i in range(1, 7)] + [f"RC{n}_OPTION" for n in range(6, 17)]),
    # compassSetupNeeded reads COMPASS_USEn of every compass whose COMPASS_DEV_IDn is not 0
    "src/AutoPilotPlugins/APM/APMSensorsComponent.cc@04b4e8ef": tuple(
        ["COMPASS_DEV_ID", "COMPASS_DEV_ID2", "COMPASS_DEV_ID3", "COMPASS_USE", "COMPASS_USE2", "COMPASS_USE3",
         "INS_ACCOFFS_X", "INS_ACCOFFS_Y", "INS_ACCOFFS_Z"]
        + [f"COMPASS_OFS{s}_{a}" for s in ("", "2", "3") for a in "XYZ"]),
    "src/AutoPilotPlugins/APM/APMSensorParams.qml@21c3e98e": tuple(
        ["COMPASS_DEV_ID", "COMPASS_DEV_ID2", "COMPASS_DEV_ID3", "COMPASS_DEC"]
        + [f"COMPASS_OFS{s}_{a}" for s in ("", "2", "3") for a in "XYZ"]),
    "src/AutoPilotPlugins/APM/APMSensorsComponent.qml@49a0b1d3": ("AHRS_ORIENTATION", "COMPASS_AUTODEC"),
    "src/AutoPilotPlugins/APM/APMPowerComponent.cc@01ff99bf": ("BATT_CAPACITY",),
    "src/AutoPilotPlugins/APM/APMPowerComponent.qml@53c4e24c": ("BATT_MONITOR",),
    "src/AutoPilotPlugins/APM/APMPowerComponentSummary.qml@6a3a6bd5": ("BATT_MONITOR",),
    "src/AutoPilotPlugins/APM/APMSafetyComponent.qml@53c4e24c": (
        "BATT_MONITOR", "ARMING_CHECK", "FS_GCS_ENABLE", "FS_THR_ENABLE", "FS_THR_VALUE", "FENCE_ACTION",
        "FENCE_ALT_MAX", "FENCE_ENABLE", "FENCE_MARGIN", "FENCE_RADIUS", "FENCE_TYPE", "LAND_SPEED", "RTL_ALT",
        "RTL_LOIT_TIME", "RTL_ALT_FINAL"),
    "src/AutoPilotPlugins/APM/APMSafetyComponentSummary.qml@08ad5b20": ("ARMING_CHECK", "BATT_MONITOR"),
    "src/FirmwarePlugin/APM/APMBatteryIndicator.qml@5f515eb6": (
        "BATT_MONITOR", "BATT_FS_LOW_ACT", "BATT_LOW_VOLT", "BATT_LOW_MAH", "BATT_CRT_VOLT", "BATT_CRT_MAH"),
    "src/FirmwarePlugin/APM/APMMainStatusIndicatorContentItem.qml@2af88ee4": (
        "FS_GCS_ENABLE", "FS_GCS_TIMEOUT", "FS_OPTIONS"),
    "src/FirmwarePlugin/APM/APMFlightModeIndicator.qml@4c246ee4": ("RTL_ALT",),   # RTL_ALT_M before 4.7
}
# other clients' unguarded reads: uav-api refuses to arm without AHRS_EKF_TYPE
OTHERS = {"uav-api": ("AHRS_EKF_TYPE",)}
# the Copter tuning page (APMTuningComponentCopter.qml@2e033034): the gains of controllers this vehicle
# does not run, and ArduCopter's AUTOTUNE: not faked (docs/mavlink.md lists the page as not applying)
NOT_APPLYING = ("ATC_RAT_RLL_P", "ATC_RAT_RLL_I", "ATC_RAT_PIT_P", "ATC_RAT_PIT_I", "PSC_ACCZ_P", "PSC_ACCZ_I",
                "MOT_SPIN_ARM", "MOT_SPIN_MIN", "AUTOTUNE_AXES")


def _download(tmp_path) -> dict[str, float]:
    """Every parameter, as QGC loads them: PARAM_REQUEST_LIST, the gaps re-read by index."""
    v = build_vehicle(state_dir=tmp_path)
    gcs = MemGcs(MavlinkCore(v, sysid=1, origin=v.origin), v)
    gcs.send(gcs.mav.param_request_list_encode(1, 1))
    got: dict[int, tuple[str, float]] = {}
    count = None
    for _ in range(4000):
        for m in gcs.step(0.02):
            if m.get_type() == "PARAM_VALUE":
                count = m.param_count
                got[m.param_index] = (m.param_id, float(m.param_value))
        if count is not None and len(got) >= count:
            break
    assert count == len(v.params) and len(got) == count
    return dict(got.values())


def test_every_parameter_qgcs_arducopter_pages_read_is_there_and_no_setup_page_is_red(tmp_path):
    params = _download(tmp_path)
    missing = {src: [n for n in names if n not in params] for src, names in {**REQUIRED, **OTHERS}.items()}
    missing = {src: names for src, names in missing.items() if names}
    assert not missing, f"Parameters are missing from firmware (QGC's popup): {missing}"

    # APMAirframeComponent::setupComplete
    assert params["FRAME_CLASS"] != 0
    # APMRadioComponent::setupComplete: every stick mapped, and one mapped channel off 1100/1900/1500
    maps = [int(params[f"RCMAP_{s}"]) for s in ("ROLL", "PITCH", "YAW", "THROTTLE")]
    assert all(m > 0 for m in maps)
    assert any((params[f"RC{c}_MIN"], params[f"RC{c}_MAX"], params[f"RC{c}_TRIM"]) != (1100, 1900, 1500)
               for c in maps)
    # APMSensorsComponent::compassSetupNeeded / accelSetupNeeded
    for suffix, ofs in (("", ""), ("2", "2"), ("3", "3")):
        if params[f"COMPASS_DEV_ID{suffix}"] != 0 and params[f"COMPASS_USE{suffix}"] != 0:
            assert all(params[f"COMPASS_OFS{ofs}_{a}"] != 0.0 for a in "XYZ"), suffix
    assert not all(params[f"INS_ACCOFFS_{a}"] == 0.0 for a in "XYZ")
    # APMPowerComponent::setupComplete
    assert params["BATT_CAPACITY"] != 0


def test_the_copter_tuning_page_is_not_faked(tmp_path):
    """ArduCopter's ATC_/PSC_ gains would be numbers nothing reads: absent, and the page said not to apply."""
    params = _download(tmp_path)
    assert not [n for n in NOT_APPLYING if n in params]
    assert not [n for n in params if n.startswith(("ATC_", "PSC_"))]


def test_qgcs_offered_failsafe_values_are_accepted(tmp_path):
    """QGC's combo boxes offer ArduCopter's whole value sets (FS_GCS_ENABLE 0..7, BATT_FS_*_ACT 0..7):
    each PARAM_SET is answered with the value set, none refused."""
    v = build_vehicle(state_dir=tmp_path)
    gcs = MemGcs(MavlinkCore(v, sysid=1, origin=v.origin), v)
    for name in ("FS_GCS_ENABLE", "BATT_FS_LOW_ACT", "BATT_FS_CRT_ACT"):
        for value in range(8):
            gcs.send(gcs.mav.param_set_encode(1, 1, name.encode(), value, mav.MAV_PARAM_TYPE_INT32))
            pv = gcs.wait_type("PARAM_VALUE", param_id=name)
            assert pv is not None and pv.param_value == value, (name, value)
