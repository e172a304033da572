"""Real-time scheduling of the graph's processes: SCHED_FIFO priorities per node kind and CPU affinity.

Owns the policy (which kind of node gets which priority), parsing the user's choice, and applying it
to one process, with the outcome reported (never silently refused). No rclpy here: the nodes call
:func:`apply` once their part of the graph is up, and the orchestrator collects the reports.

The priorities follow what ros2_control's controller manager does with its real-time thread (FIFO 50
by default), ordered by how soon each node's work is due: the corners must answer inside the cycle
they are sampled in, so they run above the plant that waits for them (60 over 50); the central M-PID
node's references are applied one cycle later (the CAN timing, control/mpid.py), so it runs below
the plant (40) and fills the slack after the corners answered instead of delaying them at the start
of the cycle; the logger is not real time at all (it is flow control only in lockstep, and in real
time it may lag). Any real-time priority is above every ordinary (SCHED_OTHER) process, so a busy
loop beside the run no longer delays a step inside this machine. It does not stop the hypervisor:
this machine's virtual CPUs are held up now and then for 1-11 ms (:func:`stolen_s`, docs/graph.md),
which no priority inside the guest can prevent.

Applied only once the graph is up, never at start: Fast DDS's discovery threads, started under
SCHED_FIFO, were seen (issue 12) to spin at that priority and pin both cores of this machine for over
a minute. By then every thread of the process exists; all of them get the policy, because the data
path runs through Fast DDS's receive threads, not only the Python thread.
"""
from __future__ import annotations

import errno
import os
import time

from ..errors import ConfigError

# SCHED_FIFO priority per node kind (1..99; Linux runs a higher number first).
PRIORITIES = {"corner": 60, "plant": 50, "mpid": 40}


def parse_affinity(text: str) -> tuple[int, ...]:
    """``"0,1"`` or ``"0-1"`` (or ``""``: leave as is) -> CPU numbers; a clear error for anything else."""
    if not text:
        return ()
    cpus: list[int] = []
    for part in text.split(","):
        part = part.strip()
        try:
            if "-" in part:
                lo, hi = (int(x) for x in part.split("-", 1))
                if hi < lo:
                    raise ValueError
                cpus.extend(range(lo, hi + 1))
            else:
                cpus.append(int(part))
        except ValueError:
            raise ConfigError(f"cpu_affinity = {text!r}: CPU numbers like 0,1 or 0-1") from None
    if any(c < 0 for c in cpus):
        raise ConfigError(f"cpu_affinity = {text!r}: CPU numbers are >= 0")
    return tuple(sorted(set(cpus)))


def check_priority(priority: int) -> int:
    if isinstance(priority, bool) or not isinstance(priority, int) or not 0 <= priority <= 99:
        raise ConfigError(f"rt_priority = {priority!r}: 0 (off) or a SCHED_FIFO priority 1..99")
    return priority


def _threads() -> list[int]:
    try:
        return sorted(int(t) for t in os.listdir("/proc/self/task"))
    except OSError:
        return [0]


def apply(priority: int, cpus: tuple[int, ...] = ()) -> dict:
    """Put every thread of this process under SCHED_FIFO ``priority`` (0: leave the policy) and on
    ``cpus`` (empty: leave the affinity). Returns what happened, for the run's report: ``applied``
    is False with ``error`` naming the refusal (EPERM without CAP_SYS_NICE or an RLIMIT_RTPRIO)."""
    # applied_monotonic_s: when (time.monotonic(), one clock for every process of the machine), so a run can
    # show that every node was under its scheduling before the plant's real-time clock started.
    report = {"priority": priority, "cpus": list(cpus), "applied": True, "error": None, "threads": 0,
              "applied_monotonic_s": time.monotonic()}
    threads = _threads()
    report["threads"] = len(threads)
    try:
        for tid in threads:
            try:
                if cpus:
                    os.sched_setaffinity(tid, cpus)
                if priority:
                    os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
            except ProcessLookupError:
                continue  # a thread that ended meanwhile
    except PermissionError as err:
        report["applied"] = False
        report["error"] = f"EPERM: {err.strerror} (SCHED_FIFO needs CAP_SYS_NICE or an RLIMIT_RTPRIO >= {priority})"
    except OSError as err:
        report["applied"] = False
        name = errno.errorcode.get(err.errno, str(err.errno))
        report["error"] = f"{name}: {err.strerror} (cpus {list(cpus)}, priority {priority})"
    return report


def stolen_s() -> float | None:
    """CPU time the hypervisor has taken from this machine's CPUs since boot [s], all CPUs together: the
    ``steal`` column of /proc/stat (None where there is no such column). Read before and after a run,
    it tells how long the virtual CPUs were held up while the run's real-time threads wanted them."""
    try:
        with open("/proc/stat") as f:
            fields = f.readline().split()
        return int(fields[8]) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return None


def summary(reports: dict[str, dict]) -> str:
    """One line for the console: how many processes got it, and every refusal by node."""
    if not reports:
        return "requested, but no node reported (none reached a running graph)"
    refused = {name: r["error"] for name, r in reports.items() if not r.get("applied")}
    if not refused:
        return f"SCHED_FIFO applied in {len(reports)} processes"
    return (f"refused in {len(refused)} of {len(reports)} processes: "
            + "; ".join(f"{name}: {error}" for name, error in sorted(refused.items())))
