"""Message classes by their ROS type name ("pkg/msg/Type"), for the recorder and the replayer."""

from __future__ import annotations

import importlib


def message_class(type_name: str):
    """The Python class of ``pkg/msg/Type``; raises LookupError when it is not installed."""
    parts = type_name.split("/")
    if len(parts) != 3 or parts[1] != "msg":
        raise LookupError(f"not a message type: {type_name!r}")
    try:
        return getattr(importlib.import_module(f"{parts[0]}.msg"), parts[2])
    except (ImportError, AttributeError):
        raise LookupError(f"message type {type_name} is not installed") from None
