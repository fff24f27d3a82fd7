"""The simulation's question to the planner: does it vouch for a plan (``/cdpr/verify_plan``)?"""

from __future__ import annotations

import time
from collections.abc import Awaitable, Callable

from cdpr_reconfig_interfaces.srv import VerifyPlan

from .. import names
from ..operation.provenance import Check
from ..vocabulary import Verdict

VERIFY_ATTEMPT = 0.5  # s one verify_plan call may take before it is sent again (a reply can be lost)


async def ask_planner(
    node, client, plan, timeout: float, next_tick: Callable[[], Awaitable]
) -> tuple[Check | None, str]:
    """The planner's answer about ``plan`` on ``client`` (a VerifyPlan client of ``node``) within
    ``timeout`` [s], waiting a control tick at a time (``next_tick``); a call whose reply is lost is
    sent again. (None, why there is none) when no answer came."""
    deadline, asked = time.monotonic() + timeout, False
    while time.monotonic() < deadline:
        if not client.service_is_ready():
            await next_tick()
            continue
        asked, future = True, client.call_async(VerifyPlan.Request(plan=plan))
        attempt_end = min(deadline, time.monotonic() + VERIFY_ATTEMPT)
        while not future.done() and time.monotonic() < attempt_end:
            await next_tick()
        if not future.done():
            client.remove_pending_request(future)
            continue
        answer = future.result()
        if answer.verdict not in set(Verdict):
            return None, f"the planner answered the unknown verdict {answer.verdict}"
        return Check(Verdict(answer.verdict), float(answer.age)), ""
    service = node.resolve_service_name(names.VERIFY_PLAN)
    if asked:
        return None, f"the planner did not answer on {service} within {timeout:g} s (verify_timeout)"
    return None, f"no planner serves {service}"
