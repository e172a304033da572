"""Per-run network namespaces: the truck's ECUs as separate hosts on one switched link, and the
interface byte counters that measure what DDS really puts on the wire.

What it owns: creating and always removing a topology of Linux network namespaces, the command
prefix that runs a process inside one of them, and reading their interface counters. Nothing
here touches the caller's own namespace: the bridge lives in a namespace of its own, every veth
pair is created inside the run's namespaces, and deleting the namespaces removes all of it.

Topology of ``NetnsTopology(["plant", "l1", "r1"])``::

    ns <run>-bus:    br0 (bridge, multicast snooping off) -- p0, p1, p2 (veth ends)
    ns <run>-plant:  eth0 10.77.0.1/24  (peer of p0), lo, route 224.0.0.0/4 dev eth0
    ns <run>-l1:     eth0 10.77.0.2/24  ...

DDS discovery (SPDP multicast 239.255.0.1) floods through the bridge; user data go unicast.
``NetnsTopology(["host"], link=False)`` gives one namespace with only a multicast-enabled
loopback: the whole graph runs in it, and its ``lo`` counters are exactly the graph's traffic.

Namespace names are ``vdcc-<pid>-<random>-<host>``: unique per run, and a namespace whose
creating process has died can be recognised and removed by :func:`remove_stale`.
Needs root (CAP_SYS_ADMIN) and the ``ip`` tool.
"""
from __future__ import annotations

import json
import os
import re
import secrets
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Mapping, Sequence

from ..errors import GraphError

NAME_PREFIX = "vdcc"
SUBNET_PREFIX = "10.77.0."
SUBNET_BITS = 24
BRIDGE = "br0"
HOST_INTERFACE = "eth0"
MULTICAST_ROUTE = "224.0.0.0/4"
_HOST_RE = re.compile(r"^[a-z0-9][a-z0-9_]{0,19}$")
_NAME_RE = re.compile(rf"^{NAME_PREFIX}-(\d+)-([0-9a-f]{{6}})-([a-z0-9_]+)$")


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    """Run one ``ip`` command; a failure is a GraphError naming the command and ip's message."""
    cmd = ["ip", *args]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if check and proc.returncode != 0:
        raise GraphError(f"network namespace setup: `{' '.join(cmd)}` failed: {proc.stderr.strip()}")
    return proc


def fastdds_udp_only_profile() -> Path:
    """config/fastdds_udp_only.xml: Fast DDS on UDPv4 only (no shared memory), for wire counting."""
    from ..params import default_config_dir

    return default_config_dir() / "fastdds_udp_only.xml"


def wire_environment(base: Mapping[str, str]) -> dict[str, str]:
    """Environment of a ROS process whose traffic must cross network interfaces to be counted.

    UDP-only transport profile (both the Fast DDS 2.x and 3.x variable names), and discovery
    range SUBNET: inside the run's own namespaces nothing else can be discovered, and the
    LOCALHOST range would replace multicast discovery by unicast announcements to a range of
    localhost ports (measured here: about 8x the discovery bytes; docs/bus.md).
    """
    env = dict(base)
    profile = str(fastdds_udp_only_profile())
    env["FASTRTPS_DEFAULT_PROFILES_FILE"] = profile
    env["FASTDDS_DEFAULT_PROFILES_FILE"] = profile
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SUBNET"
    env.pop("ROS_STATIC_PEERS", None)
    env.pop("ROS_LOCALHOST_ONLY", None)
    return env


def available() -> str | None:
    """None when namespaces can be made here, else the reason they cannot."""
    if shutil.which("ip") is None:
        return "the `ip` tool (iproute2) is not installed"
    if os.geteuid() != 0:
        return "creating network namespaces needs root"
    return None


@dataclass(frozen=True)
class InterfaceCounters:
    """Byte and packet counters of one interface (what the kernel counted, headers included)."""

    rx_bytes: int
    tx_bytes: int
    rx_packets: int
    tx_packets: int

    def __sub__(self, other: "InterfaceCounters") -> "InterfaceCounters":
        return InterfaceCounters(self.rx_bytes - other.rx_bytes, self.tx_bytes - other.tx_bytes,
                                 self.rx_packets - other.rx_packets, self.tx_packets - other.tx_packets)


def read_counters(namespace: str, interface: str) -> InterfaceCounters:
    """The kernel's counters of ``interface`` inside ``namespace`` (``ip -s -j link``)."""
    proc = _ip("-n", namespace, "-s", "-j", "link", "show", "dev", interface)
    try:
        stats = json.loads(proc.stdout)[0]["stats64"]
        return InterfaceCounters(int(stats["rx"]["bytes"]), int(stats["tx"]["bytes"]),
                                 int(stats["rx"]["packets"]), int(stats["tx"]["packets"]))
    except (ValueError, KeyError, IndexError) as err:
        raise GraphError(f"cannot read counters of {interface} in {namespace}: {proc.stdout[:200]!r}") from err


def list_namespaces() -> list[str]:
    proc = _ip("netns", "list", check=False)
    return [line.split()[0] for line in proc.stdout.splitlines() if line.strip()]


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale() -> list[str]:
    """Delete this package's namespaces whose creating process no longer exists; returns their names."""
    removed = []
    for name in list_namespaces():
        match = _NAME_RE.match(name)
        if match and not _pid_alive(int(match.group(1))):
            _ip("netns", "del", name, check=False)
            removed.append(name)
    return removed


class NetnsTopology:
    """A context manager: the namespaces exist inside ``with`` and are gone after it, error or not.

    ``hosts``: short names (lowercase letters, digits, ``_``), one namespace each. ``link=True``
    joins them with veth pairs to a bridge in a separate ``bus`` namespace; ``link=False`` is for
    a single host whose processes talk over loopback only.
    """

    def __init__(self, hosts: Sequence[str], *, link: bool = True) -> None:
        hosts = list(hosts)
        if not hosts:
            raise GraphError("network namespaces: at least one host is needed")
        bad = [h for h in hosts if not isinstance(h, str) or not _HOST_RE.match(h) or h == "bus"]
        if bad:
            raise GraphError(f"network namespaces: host names {bad!r} are not valid (lowercase letters, digits, "
                             "'_', at most 20 characters, not 'bus')")
        if len(set(hosts)) != len(hosts):
            raise GraphError(f"network namespaces: host names {hosts!r} repeat")
        if len(hosts) > 250:
            raise GraphError(f"network namespaces: {len(hosts)} hosts do not fit the /24 subnet")
        self.hosts = tuple(hosts)
        self.link = link
        self.run_id = f"{NAME_PREFIX}-{os.getpid()}-{secrets.token_hex(3)}"
        self._created: list[str] = []

    # naming ---------------------------------------------------------------------------------
    def namespace(self, host: str) -> str:
        if host not in self.hosts:
            raise GraphError(f"network namespaces: no host {host!r} in this run (hosts: {', '.join(self.hosts)})")
        return f"{self.run_id}-{host}"

    @property
    def bus_namespace(self) -> str:
        return f"{self.run_id}-bus"

    def address(self, host: str) -> str:
        """The host's IPv4 address on the link (no address without a link: loopback only)."""
        if not self.link:
            return "127.0.0.1"
        return f"{SUBNET_PREFIX}{self.hosts.index(host) + 1}"

    def interface(self, host: str) -> str:
        """The interface whose counters are this host's traffic to other hosts."""
        self.namespace(host)
        return HOST_INTERFACE if self.link else "lo"

    def exec_prefix(self, host: str) -> list[str]:
        """Prepend to a command line to run it inside ``host``'s namespace."""
        return ["ip", "netns", "exec", self.namespace(host)]

    @property
    def namespaces(self) -> tuple[str, ...]:
        return tuple(self._created)

    # life cycle -----------------------------------------------------------------------------
    def __enter__(self) -> "NetnsTopology":
        reason = available()
        if reason:
            raise GraphError(f"network namespaces unavailable: {reason}")
        try:
            self._create()
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _add_namespace(self, name: str) -> None:
        _ip("netns", "add", name)
        self._created.append(name)
        _ip("-n", name, "link", "set", "lo", "up")

    def _create(self) -> None:
        if self.link:
            bus = self.bus_namespace
            self._add_namespace(bus)
            _ip("-n", bus, "link", "add", BRIDGE, "type", "bridge")
            # Without snooping the bridge floods multicast to every port, as a hub-like vehicle bus would;
            # no querier is present, so snooping could otherwise starve SPDP discovery.
            _ip("-n", bus, "link", "set", BRIDGE, "type", "bridge", "mcast_snooping", "0")
            _ip("-n", bus, "link", "set", BRIDGE, "up")
        for index, host in enumerate(self.hosts):
            ns = self.namespace(host)
            self._add_namespace(ns)
            if not self.link:
                _ip("-n", ns, "link", "set", "lo", "multicast", "on")
                _ip("-n", ns, "route", "add", MULTICAST_ROUTE, "dev", "lo")
                continue
            port = f"p{index}"
            # Both ends are born inside the run's namespaces: the caller's namespace never sees them.
            _ip("-n", self.bus_namespace, "link", "add", port, "type", "veth", "peer", "name", HOST_INTERFACE,
                "netns", ns)
            _ip("-n", self.bus_namespace, "link", "set", port, "master", BRIDGE)
            _ip("-n", self.bus_namespace, "link", "set", port, "up")
            _ip("-n", ns, "addr", "add", f"{self.address(host)}/{SUBNET_BITS}", "dev", HOST_INTERFACE)
            _ip("-n", ns, "link", "set", HOST_INTERFACE, "up")
            _ip("-n", ns, "route", "add", MULTICAST_ROUTE, "dev", HOST_INTERFACE)

    def close(self) -> None:
        """Delete every namespace this run created (their veth ends and the bridge go with them)."""
        errors = []
        for name in reversed(self._created):
            proc = _ip("netns", "del", name, check=False)
            if proc.returncode != 0 and name in list_namespaces():
                errors.append(f"{name}: {proc.stderr.strip()}")
        self._created.clear()
        if errors:
            raise GraphError("network namespaces not removed: " + "; ".join(errors))

    # measurement ----------------------------------------------------------------------------
    def counters(self) -> dict[str, InterfaceCounters]:
        """Counters of every host's interface (``eth0`` on a link, ``lo`` for a single host)."""
        return {host: read_counters(self.namespace(host), self.interface(host)) for host in self.hosts}


def counter_delta(before: dict[str, InterfaceCounters],
                  after: dict[str, InterfaceCounters]) -> dict[str, InterfaceCounters]:
    return {host: after[host] - before[host] for host in after}


def total_tx_bytes(deltas: Iterable[InterfaceCounters]) -> int:
    """Bytes put on the wire: each frame counted once, by the host that sent it.

    On a bridge a multicast frame is received by every other host, so receive counters would count
    one transmission several times; transmit counters count it once, like the bytes on a shared bus.
    """
    return sum(d.tx_bytes for d in deltas)
