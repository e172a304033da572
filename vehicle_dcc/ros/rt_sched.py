"""Real-time scheduling of the graph's processes: SCHED_FIFO priorities per node kind and CPU affinity.

Owns the policy (which kind of node gets which priority), parsing the user's choice, and applying it
to one process, with the outcome reported (never silently refused). No rclpy here: the nodes call
:func:`apply` once their part of the graph is up, and the orchestrator collects the reports.

The priorities follow what ros2_control's controller manager does with its real-time thread (FIFO 50
by default), ordered by how soon each node's work is due: the corners must answer inside the cycle
they are sampled in, so they run above the plant that waits for them (60 over 50), except while the
plant sends a real-time step's samples, which every corner waits for (:data:`PLANT_SENDING_PRIORITY`,
70, on its main thread only and only for that stretch, as a priority ceiling); the central M-PID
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
# The plant's main thread while it sends a real-time step's samples, above the corners: a priority ceiling
# for the one stretch every corner's step depends on. At 50, each corner its sample woke took the CPU from
# the plant's sending (a woken real-time thread goes to the CPU with the lowest priority running, and with
# the other CPU busy on a corner that was the plant's), so a 6-axle step's last sample went out 2 ms
# (median) after its first and the corners' work ran one after another; at 70 the sending takes 0.15-0.3
# ms, the corners queue on the other CPU meanwhile and then use both (docs/graph.md, "Real time").
PLANT_SENDING_PRIORITY = 70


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


def check_priority(priority: int, name: str = "rt_priority") -> int:
    if isinstance(priority, bool) or not isinstance(priority, int) or not 0 <= priority <= 99:
        raise ConfigError(f"{name} = {priority!r}: 0 (off) or a SCHED_FIFO priority 1..99")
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


def set_thread_priority(priority: int) -> str | None:
    """Put the calling thread (only it) under SCHED_FIFO ``priority``; None, or the refusal in words.

    Linux reads pid 0 of sched_setparam as the calling thread, not the process. The thread must already
    be under SCHED_FIFO (:func:`apply`): this changes the priority only, a system call of about a µs."""
    try:
        os.sched_setparam(0, os.sched_param(priority))
    except PermissionError as err:
        return f"EPERM: {err.strerror} (SCHED_FIFO {priority} needs CAP_SYS_NICE or an RLIMIT_RTPRIO >= {priority})"
    except OSError as err:
        return f"{errno.errorcode.get(err.errno, str(err.errno))}: {err.strerror} (priority {priority})"
    return None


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


def refusals(reports: dict[str, dict]) -> dict[str, str]:
    """Each node's refusal in words, by node name: its scheduling, or else its priority while sending."""
    refused = {name: r["error"] for name, r in reports.items() if not r.get("applied")}
    refused.update({name: f"priority while sending: {r['sending_error']}" for name, r in reports.items()
                    if r.get("applied") and r.get("sending_error")})
    return refused


def summary(reports: dict[str, dict]) -> str:
    """One line for the console: how many processes got it, and every refusal by node."""
    if not reports:
        return "requested, but no node reported (none reached a running graph)"
    refused = refusals(reports)
    if not refused:
        return f"SCHED_FIFO applied in {len(reports)} processes"
    return (f"refused in {len(refused)} of {len(reports)} processes: "
            + "; ".join(f"{name}: {error}" for name, error in sorted(refused.items())))
