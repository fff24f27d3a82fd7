"""Hand-made /cdpr/winch_states messages for the planner's DDS tests (a test publisher stands in
for the cell)."""

from __future__ import annotations

import time

from cdpr_reconfig_interfaces.msg import CableConnection, WinchState, WinchStates


def states_msg(r, stamp_ns: int | None = None, frame_id: str = "world") -> WinchStates:
    """A WinchStates message of the readings ``r`` (``test_state_input.readings``) stamped
    ``stamp_ns`` [ns since 1970] (None: now; the planner rejects a stamp far from its clock)."""
    msg = WinchStates()
    msg.header.frame_id = frame_id
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(time.time_ns() if stamp_ns is None else stamp_ns, 10**9)
    msg.winches = [
        WinchState(
            winch_id=int(i),
            attached=bool(att),
            connection=CableConnection(frame_anchor=int(c[0]), platform_anchor=int(c[1])),
            cable_length=float(length),
            tension=float(t),
            fault=int(f),
        )
        for i, att, c, length, t, f in zip(
            *(r[k] for k in ("ids", "attached", "connections", "lengths", "tensions", "faults")), strict=True
        )
    ]
    return msg
