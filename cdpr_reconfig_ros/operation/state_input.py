"""Validation of a live winch-state message at the planner's edge (no ROS imports).

A message is plain per-winch values (ids, attached flags, connections, lengths [m], tensions [N],
fault codes). :func:`measured_state` checks them, in message order, and names the first bad field
as ``winches[i].<field>`` (``i`` the 0-based index in the message):

* ``winch_id`` unique and in 1..n (n the number of winches in the message);
* ``cable_length`` and ``tension`` finite; ``fault`` one of ``WinchState.FAULT_*``;
* an attached winch's ``connection`` names a known frame and platform anchor (0:0 refused) and
  no other attached winch has it; its ``cable_length`` is > 0 and at most :func:`length_bound`.

:func:`assess_checked` then estimates the pose and refuses the state when the forward-kinematics
fit misses the lengths by more than ``residual_tolerance`` [m] rms, or the estimate is not finite
or lies outside ``frame.bounds`` widened by :data:`POSE_MARGIN`. Every refusal is an InputError.
Whether a message is plausible as the cell's current state (its stamp, frame, and the cable
motion since the last accepted one) is :mod:`.state_intake`'s, which calls these.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import cast

import numpy as np

from .. import configuration as cfg
from ..errors import InputError
from ..robot import RobotModel
from ..vocabulary import Fault
from .current_state import FORCE_TOLERANCE, MeasuredState, StateAssessment, WinchFault, assess

LENGTH_RESIDUAL_TOLERANCE = 0.005  # m: default rms misfit of the pose estimate to the measured lengths
POSE_MARGIN = 0.1  # m: an estimated pose may lie this far outside frame.bounds


def length_bound(robot: RobotModel) -> float:
    """The longest possible free cable [m]: from the farthest frame anchor to a corner of
    ``frame.bounds`` widened by :data:`POSE_MARGIN`, plus the platform's largest anchor radius."""
    lo, hi = robot.bounds_min - POSE_MARGIN, robot.bounds_max + POSE_MARGIN
    corners = np.array([[(lo, hi)[(k >> axis) & 1][axis] for axis in range(3)] for k in range(8)])
    reach = np.linalg.norm(robot.frame_anchors[:, None, :] - corners[None], axis=2).max()
    return float(reach + np.linalg.norm(robot.platform_anchors, axis=1).max())


def measured_state(
    robot: RobotModel,
    ids: Sequence[int],
    attached: Sequence[bool],
    connections: Sequence[cfg.Cable],
    lengths: Sequence[float],
    tensions: Sequence[float],
    faults: Sequence[int],
    known: Mapping[int, cfg.Cable] | None = None,
) -> MeasuredState:
    """The validated state of one message (see the module doc); raises InputError naming the field.

    ``known`` maps winch ids to the connection they had before (a broken cable is reported
    detached): a faulted winch's :class:`WinchFault` names it.
    """
    n = len(ids)
    if n == 0:
        raise InputError("winches", "the message lists no winch")
    _check_ids(ids)
    bound = length_bound(robot)
    cables: list[tuple[int, cfg.Cable]] = []
    used: dict[cfg.Cable, int] = {}
    faulted: list[WinchFault] = []
    for i in range(n):
        field = f"winches[{i}]"
        for name, value in (("cable_length", lengths[i]), ("tension", tensions[i])):
            if not np.isfinite(value):
                raise InputError(f"{field}.{name}", f"must be finite, got {value}")
        if faults[i] not in set(Fault):
            raise InputError(f"{field}.fault", f"unknown fault code {faults[i]} (known: {_codes(Fault)})")
        cable = cast(cfg.Cable, tuple(int(x) for x in connections[i]))  # a pair once _check_connection passed
        if attached[i]:
            _check_connection(robot, cable, f"{field}.connection", used.get(cable))
            if not 0.0 < lengths[i] <= bound:
                raise InputError(
                    f"{field}.cable_length",
                    f"{lengths[i]:g} m is impossible for the attached cable {cable[0]}:{cable[1]} "
                    f"(must be > 0 and <= {bound:.3g} m, the longest cable the frame allows)",
                )
            used[cable] = ids[i]
            cables.append((i, cable))
        if faults[i] != Fault.NONE:
            had = cable if attached[i] else (known or {}).get(int(ids[i]))
            faulted.append(WinchFault(int(ids[i]), Fault(faults[i]), had, bool(attached[i])))
    rows = [i for i, _ in cables]
    return MeasuredState(
        tuple(c for _, c in cables),
        np.array([float(lengths[i]) for i in rows]),
        np.array([float(tensions[i]) for i in rows]),
        tuple(faulted),
    )


def _check_ids(ids: Sequence[int]) -> None:
    n = len(ids)
    first: dict[int, int] = {}  # winch id -> the index it is first listed at
    for i, winch in enumerate(ids):
        if not 1 <= winch <= n:
            raise InputError(f"winches[{i}].winch_id", f"{winch} is outside 1..{n} (the message lists {n} winches)")
        if winch in first:
            raise InputError(f"winches[{i}].winch_id", f"{winch} is listed twice (also winches[{first[winch]}])")
        first[winch] = i


def _check_connection(robot: RobotModel, cable: cfg.Cable, field: str, other_winch: int | None) -> None:
    a, b = cable
    if a == 0 or b == 0:
        raise InputError(field, f"an attached winch needs a connection, got {a}:{b}")
    if a not in robot.frame_ids:
        raise InputError(field, f"unknown frame anchor {a} in {a}:{b} (robot has {_span(robot.frame_ids)})")
    if b not in robot.platform_ids:
        raise InputError(field, f"unknown platform anchor {b} in {a}:{b} (robot has {_span(robot.platform_ids)})")
    if other_winch is not None:
        raise InputError(field, f"{a}:{b} is also the connection of winch {other_winch}")


def _span(ids: tuple[int, ...]) -> str:
    return f"{min(ids)}..{max(ids)}" if len(ids) == max(ids) - min(ids) + 1 else ", ".join(map(str, ids))


def _codes(enum) -> str:
    return ", ".join(f"{m.value} {m.label}" for m in enum)


def assess_checked(
    robot: RobotModel,
    state: MeasuredState,
    position: np.ndarray,
    rotation: np.ndarray,
    force_tolerance: float = FORCE_TOLERANCE,
    residual_tolerance: float = LENGTH_RESIDUAL_TOLERANCE,
) -> StateAssessment:
    """:func:`.current_state.assess` of a validated state (warm start ``position``, ``rotation``),
    refused with an InputError when the pose fit is unusable (see the module doc)."""
    try:
        result = assess(robot, state, position, rotation, force_tolerance)
    except (np.linalg.LinAlgError, ValueError, FloatingPointError) as exc:
        raise InputError("winches[].cable_length", f"the pose cannot be estimated from the lengths: {exc}") from None
    est = result.estimate
    if est.rms_residual > residual_tolerance:
        raise InputError(
            "winches[].cable_length",
            f"no pose fits the measured lengths: the best fit misses them by {est.rms_residual:.4g} m rms "
            f"(length_residual_tolerance {residual_tolerance:g} m)",
        )
    p = est.position
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(est.rotation))):
        raise InputError("winches[].cable_length", "the estimated pose is not finite")
    lo, hi = robot.bounds_min - POSE_MARGIN, robot.bounds_max + POSE_MARGIN
    if np.any(p < lo) or np.any(p > hi):
        raise InputError(
            "winches[].cable_length",
            f"the estimated position {np.round(p, 4).tolist()} m lies outside frame.bounds (+- {POSE_MARGIN:g} m)",
        )
    return result
