"""The DO items that the vehicle carries out (CONDITION_YAW, the ROI, servos and relays, the gripper, the
fence, the winch): each item turned into the :class:`mission.nav.DoAction` the executor queues for the
vehicle (:meth:`mission.executor.MissionExecutor.drain_actions`). Pure: the item and the local frame in,
the action (or why the item cannot be done) out."""
from __future__ import annotations

from mission import winch
from mission.items import Cmd, MissionItem
from mission.nav import DoAction, YawRequest

#: DO items that are carried out by the vehicle (:class:`mission.nav.DoAction`), by the kind they become
ACTION_ITEMS = {
    Cmd.CONDITION_YAW: "yaw", Cmd.DO_SET_ROI_LOCATION: "roi", Cmd.DO_SET_ROI: "roi", Cmd.DO_SET_ROI_NONE: "roi",
    Cmd.DO_SET_SERVO: "servo", Cmd.DO_REPEAT_SERVO: "repeat_servo", Cmd.DO_SET_RELAY: "relay",
    Cmd.DO_REPEAT_RELAY: "repeat_relay", Cmd.DO_GRIPPER: "gripper", Cmd.DO_FENCE_ENABLE: "fence",
    Cmd.DO_WINCH: "winch",
}


def do_action(it: MissionItem, frame) -> DoAction | str:
    """The action of DO item ``it`` (a command of :data:`ACTION_ITEMS`; ``frame``: the
    :class:`physics.geo.LocalFrame` its position is in), or why it cannot be done (a text)."""
    cmd, kind = int(it.command), ACTION_ITEMS[int(it.command)]
    if cmd == Cmd.CONDITION_YAW:
        value = YawRequest.from_condition_yaw(it.param1, it.param2, it.param3, it.param4)
        if isinstance(value, str):
            return value
    elif kind == "roi":
        value = None
        if cmd != Cmd.DO_SET_ROI_NONE and (it.x != 0.0 or it.y != 0.0):
            e, n, _ = frame.to_enu(it.x, it.y, frame.alt0)
            value = (float(e), float(n))      # (no gimbal: only the bearing matters)
    elif kind in ("servo", "relay"):
        value = (int(it.param1), int(it.param2) if kind == "servo" else it.param2)
    elif kind == "repeat_servo":
        value = (int(it.param1), int(it.param2), int(it.param3), float(it.param4))
    elif kind == "repeat_relay":
        value = (int(it.param1), int(it.param2), float(it.param3))
    elif kind == "fence":
        value = (float(it.param1), float(it.param2))
    elif kind == "winch":
        value = winch.parse(it.param1, it.param2, it.param3, it.param4)
        if isinstance(value, str):
            return value
    else:
        value = int(it.param2)
    return DoAction(kind, value, it.seq)
