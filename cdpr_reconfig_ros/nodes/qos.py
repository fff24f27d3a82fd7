"""The QoS profiles of the /cdpr topics (one place, so publishers, subscribers and recorders agree)."""

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

#: plans, execution status, robot description: late joiners get the last message.
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: winch states and poses, every control tick.
STATE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
#: execution status: transient local like LATCHED, but the writer keeps the last 10 so that the
#: statuses of steps finished within one DDS heartbeat (~0.1 s) are all delivered.
STATUS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
