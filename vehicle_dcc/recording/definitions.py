"""Message definitions, type hashes and QoS profiles as rosbag2 stores them in a bag.

A bag's MCAP schemas carry each type's full ``.msg`` text with its dependencies (as rosbag2 writes
it), found in the installed interface packages; ``metadata.yaml`` carries each topic's QoS as
rosbag2's YAML. Both are what ``ros2 bag``, rosbags and mcap_ros2 expect to read.
"""
from __future__ import annotations

import json
import os
import re
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from ..errors import BagError

PROFILE = "ros2"
SCHEMA_ENCODING = "ros2msg"
MESSAGE_ENCODING = "cdr"

DEFINITION_SEPARATOR = "=" * 80

_PRIMITIVE_TYPES = frozenset({
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
    "int32", "uint32", "int64", "uint64", "string", "wstring",
})
# A field's type at the start of a line: "pkg/Type[] name", "float64[9] name" (as rosbag2 parses .msg).
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_BOUNDED_STRING = re.compile(r"^w?string<=\d+$")




def interface_share_dirs() -> list[Path]:
    """Where ``<pkg>/msg/<Type>.msg`` files are looked up: AMENT_PREFIX_PATH, then this interpreter's prefix."""
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    prefixes.append(sys.prefix)
    seen: list[Path] = []
    for prefix in prefixes:
        share = Path(prefix) / "share"
        if share.is_dir() and share not in seen:
            seen.append(share)
    return seen


def split_type_name(type_name: str) -> tuple[str, str]:
    """``"sensor_msgs/msg/Imu"`` or ``"sensor_msgs/Imu"`` -> ``("sensor_msgs", "Imu")``."""
    parts = type_name.split("/")
    if len(parts) == 3 and parts[1] == "msg":
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise BagError(f"message type {type_name!r} is not of the form package/msg/Type")


def _message_file(type_name: str, suffix: str) -> Path:
    package, name = split_type_name(type_name)
    for share in interface_share_dirs():
        candidate = share / package / "msg" / f"{name}{suffix}"
        if candidate.is_file():
            return candidate
    searched = ", ".join(str(s) for s in interface_share_dirs())
    raise BagError(f"no definition {package}/msg/{name}{suffix} for message type {type_name!r} (searched {searched})")


def _dependencies(text: str, package: str) -> list[str]:
    deps: set[str] = set()
    for match in _FIELD_TYPE.finditer(text):
        token = match.group(1)
        if token in _PRIMITIVE_TYPES or _BOUNDED_STRING.match(token):
            continue
        deps.add(token if "/" in token else f"{package}/{token}")
    return sorted(deps)  # rosbag2 keeps them in a std::set: sorted order


def message_definition_text(type_name: str) -> str:
    """The complete ``ros2msg`` definition of a type, built as rosbag2 builds it.

    The type's own .msg text first, then every nested type depth first in sorted order, each once,
    after a line of 80 ``=`` and a ``MSG: pkg/Type`` line (the name as the field spells it).
    """
    seen: set[str] = set()

    def append(name: str) -> str:
        package, _ = split_type_name(name)
        text = _message_file(name, ".msg").read_text()
        out = text
        for dep in _dependencies(text, package):
            if dep not in seen:
                seen.add(dep)
                out += f"\n{DEFINITION_SEPARATOR}\nMSG: {dep}\n" + append(dep)
        return out

    return append(type_name)


def type_description_hash(type_name: str) -> str:
    """REP 2011 type hash (``RIHS01_...``) from the rosidl-generated ``<Type>.json``; "" if not there."""
    package, name = split_type_name(type_name)
    try:
        doc = json.loads(_message_file(type_name, ".json").read_text())
    except (BagError, ValueError):
        return ""
    full = f"{package}/msg/{name}"
    for entry in doc.get("type_hashes", []):
        if entry.get("type_name") == full:
            return str(entry.get("hash_string", ""))
    return ""


def canonical_type_name(type_name: str) -> str:
    package, name = split_type_name(type_name)
    return f"{package}/msg/{name}"




_INFINITE = (9223372036, 854775807)  # RMW_DURATION_INFINITE as sec, nsec


@dataclass(frozen=True)
class QosProfile:
    """One offered QoS profile in rosbag2's metadata version 9 vocabulary (strings, sec/nsec pairs)."""

    history: str = "keep_last"
    depth: int = 10
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline: tuple[int, int] = _INFINITE
    lifespan: tuple[int, int] = _INFINITE
    liveliness: str = "automatic"
    liveliness_lease_duration: tuple[int, int] = _INFINITE
    avoid_ros_namespace_conventions: bool = False

    def to_dict(self) -> dict[str, Any]:
        def t(v: tuple[int, int]) -> dict[str, int]:
            return {"sec": int(v[0]), "nsec": int(v[1])}

        return {
            "history": self.history, "depth": int(self.depth), "reliability": self.reliability,
            "durability": self.durability, "deadline": t(self.deadline), "lifespan": t(self.lifespan),
            "liveliness": self.liveliness, "liveliness_lease_duration": t(self.liveliness_lease_duration),
            "avoid_ros_namespace_conventions": bool(self.avoid_ros_namespace_conventions),
        }


def qos_profiles_yaml(profiles: Sequence[QosProfile]) -> str:
    """The ``offered_qos_profiles`` channel metadata string (a YAML sequence, as rosbag2 dumps it)."""
    return yaml.safe_dump([p.to_dict() for p in profiles], sort_keys=False, default_flow_style=False)
