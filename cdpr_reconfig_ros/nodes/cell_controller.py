"""``cell_controller``: an example cell controller, the second user of the plan topic.

Subscribes /cdpr/reconfiguration_plan, /cdpr/execution_status and /cdpr/winch_states and prints
each plan when it arrives and each step as the cell finishes it (measured against planned
tensions, pose error). ``--exit-after-plan`` ends it when a plan's execution ends (for scripts).
"""

from __future__ import annotations

import argparse
import sys

import rclpy
from cdpr_reconfig_interfaces.msg import ExecutionStatus, ReconfigurationPlan, WinchStates
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from .. import configuration as cfg
from .. import names
from ..vocabulary import Action, ExecutionState
from . import conversions as conv
from .qos import LATCHED, STATE
from .spin import default_dds_transports

ENDED = {
    ExecutionStatus.STATE_DONE,
    ExecutionStatus.STATE_REFUSED,
    ExecutionStatus.STATE_HOLDING,
    ExecutionStatus.STATE_FAULT,
}


class CellController(Node):
    def __init__(self, exit_after_plan: bool):
        super().__init__(names.CELL_CONTROLLER_NODE)
        self.plan: ReconfigurationPlan | None = None
        self.printed = 0
        self.winches = 0
        self.finished = False
        self.exit_after_plan = exit_after_plan
        plan_topic = names.absolute(names.RECONFIGURATION_PLAN)
        self.create_subscription(ReconfigurationPlan, plan_topic, self._on_plan, LATCHED)
        self.create_subscription(ExecutionStatus, names.absolute(names.EXECUTION_STATUS), self._on_status, 100)
        self.create_subscription(WinchStates, names.absolute(names.WINCH_STATES), self._on_states, STATE)
        print(f"{names.CELL_CONTROLLER_NODE}: waiting for a plan on {plan_topic}", flush=True)

    def _on_states(self, msg: WinchStates):
        self.winches = sum(w.attached for w in msg.winches)

    def _on_plan(self, msg: ReconfigurationPlan):
        self.plan, self.printed = msg, 0
        print(
            f"plan: {len(msg.steps)} steps, {cfg.format_cables(conv.cables_of(msg.initial_configuration))} -> "
            f"{cfg.format_cables(conv.cables_of(msg.final_configuration))}: {msg.message}",
            flush=True,
        )

    def _on_status(self, msg: ExecutionStatus):
        plan = self.plan
        if plan is None or not msg.step_count:
            return
        while self.printed < min(msg.steps_completed, len(plan.steps)):
            self._print_step(plan, self.printed, msg)
            self.printed += 1
        if msg.state in ENDED:
            print(f"execution {conv.name_of(ExecutionState, msg.state)}: {msg.message}", flush=True)
            self.finished = self.exit_after_plan

    def _print_step(self, plan: ReconfigurationPlan, i: int, status: ExecutionStatus):
        step = plan.steps[i]
        cable = f" {step.cable.frame_anchor}:{step.cable.platform_anchor}" if step.cable.frame_anchor else ""
        line = (
            f"step {i:>2}/{len(plan.steps) - 1} {conv.name_of(Action, step.action)}{cable}: "
            f"{len(step.configuration)} cables"
        )
        if i == status.steps_completed - 1:  # the status reports this step's end as measured
            worst = max(
                (abs(m - p) for m, p in zip(status.tensions, status.planned_tensions, strict=False)), default=0.0
            )
            line += (
                f", tensions within {worst:.3f} N of plan, pose error {status.position_error * 1000:.3f} mm, "
                f"{self.winches} winches attached"
            )
        print(line, flush=True)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="cell_controller", description=__doc__.splitlines()[0])
    parser.add_argument("--exit-after-plan", action="store_true", help="exit when a plan's execution ends")
    args, ros_args = parser.parse_known_args(argv)
    default_dds_transports()
    rclpy.init(args=ros_args)
    node = None
    try:
        executor = SingleThreadedExecutor()
        node = CellController(args.exit_after_plan)  # prints its ready line: the executor exists by then
        executor.add_node(node)
        while not node.finished and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:  # noqa: BLE001 - a signal may invalidate the context mid-spin: a clean stop
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
