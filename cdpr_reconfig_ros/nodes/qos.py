"""The QoS profiles of the /cdpr topics (one place, so publishers, subscribers and recorders agree)."""

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

#: plans, execution status, robot description: late joiners get the last message.
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: winch states and poses, every control tick.
STATE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
#: the planning service: a burst of calls from many clients is held until taken (depth 10 drops some).
SERVICE = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
#: execution status: transient local like LATCHED, but the writer keeps the last 10 so that the
#: statuses of steps finished within one DDS heartbeat (~0.1 s) are all delivered.
STATUS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: s between two execution statuses when nothing changes (winch_sim_node republishes the last one):
#: a late joiner's first statuses may be that history, a status this much older than the winch
#: states of the same node is not the current one.
STATUS_PERIOD = 0.5


def profile_dict(qos: QoSProfile) -> dict:
    """An rclpy profile (e.g. a publisher's offered QoS) as a bag stores it (:mod:`..bag.qos`)."""
    from ..bag.qos import POLICY_NAMES

    def duration(d):
        return {"sec": d.nanoseconds // 10**9, "nsec": d.nanoseconds % 10**9}

    return {
        "history": POLICY_NAMES["history"][int(qos.history)],
        "depth": int(qos.depth),
        "reliability": POLICY_NAMES["reliability"][int(qos.reliability)],
        "durability": POLICY_NAMES["durability"][int(qos.durability)],
        "deadline": duration(qos.deadline),
        "lifespan": duration(qos.lifespan),
        "liveliness": POLICY_NAMES["liveliness"][int(qos.liveliness)],
        "liveliness_lease_duration": duration(qos.liveliness_lease_duration),
        "avoid_ros_namespace_conventions": bool(qos.avoid_ros_namespace_conventions),
    }


def profile_of(stored: dict) -> QoSProfile:
    """The rclpy profile of a stored one; ``unknown`` policies become the system default."""
    from rclpy.duration import Duration
    from rclpy.qos import HistoryPolicy, LivelinessPolicy

    from ..bag.qos import POLICY_NAMES, normalise

    p = normalise(stored)

    def policy(key, enum):
        try:
            return enum(POLICY_NAMES[key].index(p[key])) if p[key] != "unknown" else enum(0)
        except ValueError:  # a name rclpy has no policy for (manual_by_node, a misspelling)
            return enum(0)

    def duration(key):
        return Duration(nanoseconds=p[key]["sec"] * 10**9 + p[key]["nsec"])

    return QoSProfile(
        history=policy("history", HistoryPolicy),
        depth=p["depth"],
        reliability=policy("reliability", ReliabilityPolicy),
        durability=policy("durability", DurabilityPolicy),
        deadline=duration("deadline"),
        lifespan=duration("lifespan"),
        liveliness=policy("liveliness", LivelinessPolicy),
        liveliness_lease_duration=duration("liveliness_lease_duration"),
        avoid_ros_namespace_conventions=p["avoid_ros_namespace_conventions"],
    )


def subscription_profile(offered: list[QoSProfile]) -> QoSProfile:
    """What a recorder or the live relay requests so that it matches every publisher (rosbag2's
    ``adapt_request_to_offers``): reliable / transient local only when all publishers offer it,
    keep last 100: a reader's history holds what arrived until Python takes it, so a process held
    up for 0.3 s (a loaded machine) would lose the oldest 50 Hz samples with rosbag2's 10."""
    reliable = bool(offered) and all(q.reliability == ReliabilityPolicy.RELIABLE for q in offered)
    latched = bool(offered) and all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offered)
    return QoSProfile(
        depth=100,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


#: action feedback (server and clients): one feedback per finished step arrives in bursts.
FEEDBACK = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
