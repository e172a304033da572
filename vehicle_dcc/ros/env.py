"""Isolation of ROS 2 runs: which DDS domain a run uses and how far discovery reaches.

Every run (and every test session) gets its own ``ROS_DOMAIN_ID`` with discovery kept on
localhost, so two runs on one machine never see each other's nodes. Fast DDS maps a domain id to
UDP ports; ids 0..101 are the portable range on Linux. No rclpy import here: the orchestrator sets
this environment for child processes before any of them initialises ROS.
"""
from __future__ import annotations

import os
import random

from ..errors import ConfigError

MAX_DOMAIN_ID = 101
# The line every node logs once it is built and about to spin: from then on SIGTERM is a clean
# shutdown (a logger finishes its bag). The orchestrator looks for it in a restarted node's log.
READY_LOG_MARK = "vehicle_dcc node ready"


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
    profile = fastdds_profile()
    if profile is not None:
        env.setdefault(PROFILES_ENV, str(profile))
    return env


PROFILES_ENV = "FASTRTPS_DEFAULT_PROFILES_FILE"  # Fast DDS 2.x (Jazzy) reads its XML profiles from here


def fastdds_profile():
    """config/fastdds_profile.xml (participants re-announce every 0.5 s, so a late plant finds the graph
    at once; reliable writers wake Fast DDS's event thread once per 50 ms, not per sample; see the file),
    or None where the config directory has none."""
    from ..params import default_config_dir  # noqa: PLC0415

    try:
        path = default_config_dir() / "fastdds_profile.xml"
    except ConfigError:  # no config directory: run with Fast DDS's own defaults
        return None
    return path if path.is_file() else None


CLAIMED_ENV = "VEHICLE_DCC_DOMAIN_CLAIMED"


class DomainClaim:
    """Holds a DDS domain id for one run, so two concurrent runs on this machine never share one.

    The claim is an exclusive ``flock`` on ``<tmp>/vehicle_dcc_domain_<id>.lock``; the kernel
    releases it when the process ends, however it ends, so a crashed run leaves no stale claim.
    Two runs with identical node names on one domain would drive each other's plants; in different
    ROS namespaces (``namespace``, each node and topic of a run under it) they never meet, so the claim
    is of a (domain, namespace) pair: two trucks, /truck1 and /truck2, may share a domain.
    A process that holds a claim for runs it starts itself (a test session) sets
    ``VEHICLE_DCC_DOMAIN_CLAIMED`` to the id; runs in it and its children then use that domain.
    """

    def __init__(self, preferred: int | None = None, *, lock_dir: str | None = None, namespace: str = "/") -> None:
        import tempfile  # noqa: PLC0415

        # the root namespace keeps the lock name of the runs before namespaces; tokens hold no '.'
        self.lock_suffix = "" if namespace == "/" else "_ns_" + namespace.strip("/").replace("/", ".")
        self.namespace = namespace

        self.lock_dir = lock_dir or tempfile.gettempdir()
        self.preferred = None if preferred is None else validate_domain_id(preferred)
        self.domain_id: int | None = None
        self._file = None

    def _try(self, domain: int) -> bool:
        import fcntl  # noqa: PLC0415

        handle = open(os.path.join(self.lock_dir, f"vehicle_dcc_domain_{domain}{self.lock_suffix}.lock"),  # noqa: SIM115
                      "a+")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            return False
        handle.seek(0)
        handle.truncate()
        handle.write(f"{os.getpid()}\n")
        handle.flush()
        self._file = handle
        self.domain_id = domain
        return True

    def __enter__(self) -> "DomainClaim":
        inherited = os.environ.get(CLAIMED_ENV, "")
        if self.preferred is not None and inherited == str(self.preferred):
            # An enclosing process (a test session, an orchestrating script) holds this claim for us.
            self.domain_id = self.preferred
            return self
        if self.preferred is not None:
            if not self._try(self.preferred):
                where = "" if self.namespace == "/" else f" in namespace {self.namespace}"
                raise ConfigError(f"ROS_DOMAIN_ID = {self.preferred}: another vehicle_dcc run on this machine is using "
                                  f"it{where}; give another id (or --namespace), or unset ROS_DOMAIN_ID to pick a free one")
            return self
        candidates = list(range(1, MAX_DOMAIN_ID + 1))
        random.Random(pick_domain_id()).shuffle(candidates)
        for domain in candidates:
            if self._try(domain):
                return self
        raise ConfigError(f"no free ROS domain id in 1..{MAX_DOMAIN_ID}: every one is claimed by a vehicle_dcc run")

    def __exit__(self, *exc) -> None:
        if self._file is not None:
            self._file.close()  # closing the descriptor releases the flock
            self._file = None
