"""The spec checks every part of a study spec shares: each failure one ConfigError line naming where."""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping

from ..errors import ConfigError


def fail(where: str, text: str):
    raise ConfigError(f"{where}: {text}")


def number(value: Any, where: str, *, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        fail(where, f"{value!r} is not a finite number")
    if positive and value <= 0:
        fail(where, f"{value!r}: must be > 0")
    return float(value)


def as_list(value: Any, where: str) -> list:
    if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple)):
        value = [value]
    if not value:
        fail(where, "an empty axis (give at least one value)")
    return list(value)


def mapping(value: Any, where: str, keys: tuple[str, ...] | None = None) -> dict:
    if not isinstance(value, Mapping):
        fail(where, f"expected a mapping, got {value!r}")
    if keys is not None:
        unknown = sorted(set(map(str, value)) - set(keys))
        if unknown:
            fail(where, f"unknown key(s) {', '.join(unknown)} (known: {', '.join(keys)})")
    return dict(value)


def resolve_path(text: str, spec_dir: Path) -> Path:
    path = Path(text)
    if not path.is_absolute() and (spec_dir / path).exists():
        return spec_dir / path
    return path
