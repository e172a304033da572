"""A hang guard for test subprocesses that does not fire because the machine is busy.

A wall-clock ``timeout=`` on ``subprocess.run`` mistakes a starved child for a hung one: at load
average 35 on this 2-core machine, ``vehicle-dcc report --plots`` (about 7 s of CPU) ran out of its
120 s and test_bag failed. This guard watches the child's own CPU time (/proc/<pid>/stat, user +
system) instead: it kills the child only when it has used no CPU for ``idle_s`` seconds (blocked
for good: a deadlock, a read nobody answers) or more than ``cpu_s`` seconds of CPU in all (a loop
that never ends). Neither depends on how many other processes share the cores.
"""
from __future__ import annotations

import os
import subprocess
import time

_TICKS = os.sysconf("SC_CLK_TCK")


def _cpu_s(pid: int) -> float | None:
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / _TICKS  # utime, stime (fields 14, 15 of stat)


def run_guarded(argv: list[str], *, idle_s: float = 60.0, cpu_s: float = 300.0,
                **kwargs) -> subprocess.CompletedProcess:
    """``subprocess.run(argv, capture_output=True, text=True, **kwargs)`` under the CPU-based guard."""
    with subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kwargs) as proc:
        used, last_progress = 0.0, time.monotonic()
        while True:
            try:
                out, err = proc.communicate(timeout=1.0)
                return subprocess.CompletedProcess(argv, proc.returncode, out, err)
            except subprocess.TimeoutExpired:
                pass
            now_used = _cpu_s(proc.pid)
            if now_used is None:
                continue  # exited between the two calls: the next communicate() collects it
            if now_used > used:
                used, last_progress = now_used, time.monotonic()
            why = (f"used no CPU for {idle_s:g} s" if time.monotonic() - last_progress > idle_s
                   else f"used more than {cpu_s:g} s of CPU" if used > cpu_s else None)
            if why:
                proc.kill()
                out, err = proc.communicate()
                raise AssertionError(f"{argv} {why} (hung); stdout: {out[-2000:]!r}; stderr: {err[-2000:]!r}")
