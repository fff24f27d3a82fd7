"""The ``ros2msg`` schema text of a message type, with every dependency embedded as rosbag2 does.

Follows rosbag2's ``LocalMessageDefinitionSource::get_full_text`` (rosbag2_cpp, Jazzy): the
top-level ``.msg`` file verbatim (comments kept) first, then for each dependency not yet
embedded, depth first and in sorted order per file, ``"\\n"``, a line of 80 ``=``, a line
``MSG: pkg/Type`` (the name as the field spells it, package added when the field omits it), and
that type's ``.msg`` text. Dependencies are found with rosbag2's field-type regex.
"""

from __future__ import annotations

import re
from pathlib import Path

from ..share import NotInstalled, share_directory

#: rosbag2's PACKAGE_TYPENAME_REGEX: pkg/Type or pkg/msg/Type.
TYPE_NAME = re.compile(r"^([a-zA-Z0-9_]+)/(?:msg/)?([a-zA-Z0-9_]+)$")
#: rosbag2's MSG_FIELD_TYPE_REGEX: the type of each field line.
FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
PRIMITIVE_TYPES = frozenset(
    {
        "bool",
        "byte",
        "char",
        "float32",
        "float64",
        "int8",
        "uint8",
        "int16",
        "uint16",
        "int32",
        "uint32",
        "int64",
        "uint64",
        "string",
    }
)
DELIMITER = "=" * 80 + "\n"
MAX_DEPTH = 50  # rosbag2's ROSBAG2_CPP_LOCAL_MESSAGE_DEFINITION_SOURCE_MAX_RECURSION_DEPTH


class DefinitionNotFound(LookupError):
    """No installed ``.msg`` file for a type."""


def msg_file(type_name: str) -> Path:
    """The installed ``share/PKG/msg/Type.msg`` of ``pkg/Type`` or ``pkg/msg/Type`` (:mod:`..share`)."""
    match = TYPE_NAME.match(type_name)
    if match is None:
        raise DefinitionNotFound(f"not a message type name: {type_name!r}")
    try:
        share = share_directory(match[1])
    except NotInstalled:
        raise DefinitionNotFound(f"package {match[1]!r} of {type_name!r} is not installed") from None
    path = share / "msg" / f"{match[2]}.msg"
    if not path.is_file():
        raise DefinitionNotFound(f"no {path}")
    return path


def dependencies(text: str, package: str) -> list[str]:
    """The non-primitive field types of one ``.msg`` text, sorted (rosbag2 keeps a std::set)."""
    deps = set()
    for match in FIELD_TYPE.finditer(text):
        name = match[1]
        if name not in PRIMITIVE_TYPES:
            deps.add(name if "/" in name else f"{package}/{name}")
    return sorted(deps)


def full_text(type_name: str, read=lambda name: msg_file(name).read_text(encoding="utf-8")) -> str:
    """The complete ``ros2msg`` definition of ``type_name`` ("pkg/msg/Type"); raises
    DefinitionNotFound when a ``.msg`` file is missing. ``read`` maps a type name to its text."""
    seen: set[str] = set()

    def append(name: str, depth: int) -> str:
        if depth <= 0:
            raise DefinitionNotFound(f"recursion deeper than {MAX_DEPTH} resolving {type_name}")
        text = read(name)
        result = text
        for dep in dependencies(text, name.split("/", 1)[0]):  # the package of pkg/msg/Type
            if dep not in seen:
                seen.add(dep)
                result += "\n" + DELIMITER + f"MSG: {dep}\n" + append(dep, depth - 1)
        return result

    return append(type_name, MAX_DEPTH)
