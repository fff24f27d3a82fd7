"""Offered QoS profiles as rosbag2 stores them (rosbag2_storage ``qos.cpp``, Jazzy, version 9).

A profile is a dict ``{history, depth, reliability, durability, deadline, lifespan, liveliness,
liveliness_lease_duration, avoid_ros_namespace_conventions}``: policies as rmw's strings
(``keep_last``, ``reliable``, ``transient_local``, ``automatic``, ... or ``unknown``), durations
as ``{sec, nsec}``. metadata.yaml (version 9) holds a list of them per topic; the MCAP channel
metadata ``offered_qos_profiles`` holds the same list dumped as a YAML string. Older bags
(version <= 8) write the policies as rmw's integers; :func:`normalise` reads both.
"""

from __future__ import annotations

import yaml

#: rmw enum values -> the names rosbag2 writes from version 9 on (index = enum value).
POLICY_NAMES = {
    "history": ("system_default", "keep_last", "keep_all", "unknown"),
    "reliability": ("system_default", "reliable", "best_effort", "unknown", "best_available"),
    "durability": ("system_default", "transient_local", "volatile", "unknown", "best_available"),
    "liveliness": ("system_default", "automatic", "manual_by_node", "manual_by_topic", "unknown", "best_available"),
}
DURATIONS = ("deadline", "lifespan", "liveliness_lease_duration")
INFINITE = {"sec": 9223372036, "nsec": 854775807}  # RMW_DURATION_INFINITE
#: the "infinity" of Foxy's rmw implementations, read as INFINITE (rosbag2 does the same).
FOXY_INFINITIES = (
    (0x7FFFFFFFFFFFFFFF // 10**9, 0x7FFFFFFFFFFFFFFF % 10**9),
    (0x7FFFFFFF, 0xFFFFFFFF),
    (0x7FFFFFFF, 0x7FFFFFFF),
)
#: rosbag2's Rosbag2QoS{}: rclcpp::QoS(10), rmw_qos_profile_default.
DEFAULT = {
    "history": "keep_last",
    "depth": 10,
    "reliability": "reliable",
    "durability": "volatile",
    "deadline": {"sec": 0, "nsec": 0},
    "lifespan": {"sec": 0, "nsec": 0},
    "liveliness": "system_default",
    "liveliness_lease_duration": {"sec": 0, "nsec": 0},
    "avoid_ros_namespace_conventions": False,
}
COMPATIBILITY_KEYS = ("reliability", "durability", "deadline", "liveliness", "liveliness_lease_duration")


def normalise(profile: dict) -> dict:
    """One stored profile (version 9 strings or older integers) in the version 9 form."""
    out = {}
    for key, default in DEFAULT.items():
        value = profile.get(key, default)
        if key in POLICY_NAMES:
            names = POLICY_NAMES[key]
            value = names[value] if isinstance(value, int) and 0 <= value < len(names) else str(value)
        elif key in DURATIONS:
            sec, nsec = int(value["sec"]), int(value["nsec"])
            value = dict(INFINITE) if (sec, nsec) in FOXY_INFINITIES else {"sec": sec, "nsec": nsec}
        elif key == "depth":
            value = int(value)
        else:
            value = bool(value)
        out[key] = value
    return out


def parse_profiles(stored) -> list[dict]:
    """The profiles of a metadata.yaml topic or a channel's metadata: a list, or a YAML string of one."""
    if isinstance(stored, str):
        stored = yaml.safe_load(stored) if stored.strip() else []
    if not isinstance(stored, list):
        raise ValueError(f"offered_qos_profiles is not a list: {stored!r}")
    return [normalise(p) for p in stored]


def dump_profiles(profiles: list[dict]) -> str:
    """The channel-metadata string (rosbag2's ``serialize_rclcpp_qos_vector``: a YAML block list)."""
    return yaml.safe_dump([normalise(p) for p in profiles], sort_keys=False, default_flow_style=False).rstrip("\n")


def playback_profile(profiles: list[dict]) -> dict:
    """The profile a player offers for a topic (rosbag2's ``adapt_offer_to_recorded_offers``): the
    recorded one with history keep_last 10 when every publisher offered the same compatibility
    policies, else rosbag2's default (reliable, volatile)."""
    if not profiles:
        return dict(DEFAULT)
    first = normalise(profiles[0])
    if all(all(normalise(p)[k] == first[k] for k in COMPATIBILITY_KEYS) for p in profiles[1:]):
        return {**first, "history": "keep_last", "depth": DEFAULT["depth"]}
    return dict(DEFAULT)
