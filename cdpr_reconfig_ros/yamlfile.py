"""Reading a YAML file strictly: UTF-8 only, duplicate keys refused, YAML 1.2 numbers.

PyYAML follows YAML 1.1, where ``9.0e10`` (no sign in the exponent) is a string; the loader here
reads it as the number a user means, so that a string is never silently taken for a number.
"""

from __future__ import annotations

import re
from pathlib import Path

import yaml

from .errors import InputError

FLOAT_12 = re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$")


class StrictLoader(yaml.SafeLoader):
    """SafeLoader that refuses a mapping key given twice (PyYAML would keep the last one)."""

    def construct_mapping(self, node, deep=False):
        self.flatten_mapping(node)
        seen: dict = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            try:
                first = seen.setdefault(key, key_node)
            except TypeError:
                raise yaml.constructor.ConstructorError(
                    "while constructing a mapping",
                    node.start_mark,
                    f"found an unhashable key {key!r}",
                    key_node.start_mark,
                ) from None
            if first is not key_node:
                raise yaml.constructor.ConstructorError(
                    "while constructing a mapping",
                    node.start_mark,
                    f"found duplicate key {key!r} (first at line {first.start_mark.line + 1})",
                    key_node.start_mark,
                )
        return super().construct_mapping(node, deep)


StrictLoader.add_implicit_resolver("tag:yaml.org,2002:float", FLOAT_12, list("-+0123456789."))


def load_yaml(path: str | Path, option: str):
    """The data of a YAML file; InputError naming ``option`` (e.g. ``--robot``) and the file when
    it cannot be read, is not UTF-8 or is not valid YAML."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise InputError(option, f"cannot read {path}: {exc.strerror}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(
            option, f"{path} is not UTF-8 text: byte 0x{raw[exc.start]:02x} at offset {exc.start}"
        ) from None
    return parse_yaml(text, option, str(path))


def parse_yaml(text: str, option: str, source: str):
    """The data of YAML ``text``; InputError naming ``option`` and ``source`` (a file, a topic)
    when it is not valid YAML."""
    try:
        return yaml.load(text, Loader=StrictLoader)
    except yaml.YAMLError as exc:
        raise InputError(option, f"{source} is not valid YAML: {exc}") from None
    except RecursionError:
        raise InputError(option, f"{source} is nested too deeply") from None
