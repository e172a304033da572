"""Isolation of ROS 2 runs: which DDS domain a run uses and how far discovery reaches.

Every run (and every test session) gets its own ``ROS_DOMAIN_ID`` with discovery kept on
localhost, so two runs on one machine never see each other's nodes. Fast DDS maps a domain id to
UDP ports; ids 0..101 are the portable range on Linux. No rclpy import here: the orchestrator sets
this environment for child processes before any of them initialises ROS.
"""
from __future__ import annotations

import os
import random

from .errors import ConfigError

MAX_DOMAIN_ID = 101


def validate_domain_id(value: int | str) -> int:
    try:
        domain = int(value)
    except (TypeError, ValueError) as err:
        raise ConfigError(f"ROS_DOMAIN_ID = {value!r}: must be a whole number from 0 to {MAX_DOMAIN_ID}") from err
    if not 0 <= domain <= MAX_DOMAIN_ID:
        raise ConfigError(f"ROS_DOMAIN_ID = {value!r}: must be a whole number from 0 to {MAX_DOMAIN_ID}")
    return domain


def pick_domain_id(seed: int | None = None) -> int:
    """A domain id in 1..101 that differs between concurrent processes with high probability."""
    rng = random.Random(seed if seed is not None else (os.getpid() << 16) ^ int.from_bytes(os.urandom(4), "little"))
    return rng.randint(1, MAX_DOMAIN_ID)


def isolated_environment(domain_id: int, base: dict[str, str] | None = None, *,
                         localhost_only: bool = True) -> dict[str, str]:
    """Environment for a ROS process of one run: its domain and localhost-only discovery."""
    env = dict(os.environ if base is None else base)
    env["ROS_DOMAIN_ID"] = str(validate_domain_id(domain_id))
    if localhost_only:
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        env.pop("ROS_LOCALHOST_ONLY", None)  # deprecated in Jazzy; the range above replaces it
    env.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    env["PYTHONUNBUFFERED"] = "1"
    return env
