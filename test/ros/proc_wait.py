"""Waits on a test's own node processes under a CPU-time hang guard, as test/proc_guard.py's run_guarded:
a process that used no CPU for ``idle_s`` is hung; one that is only starved on a busy machine is not."""
from __future__ import annotations

import os
import subprocess
import time
from pathlib import Path
from typing import Mapping

from proc_guard import _cpu_s


class CpuIdle:
    """Tells when ``proc`` last used CPU (polled through /proc/<pid>/stat)."""

    def __init__(self, proc: subprocess.Popen, idle_s: float = 60.0):
        self.proc, self.idle_s = proc, idle_s
        self.used, self.since = 0.0, time.monotonic()

    def hung(self) -> bool:
        now_used = _cpu_s(self.proc.pid)
        if now_used is not None and now_used > self.used:
            self.used, self.since = now_used, time.monotonic()
        return time.monotonic() - self.since > self.idle_s


def wait_for_file(path: Path, proc: subprocess.Popen) -> None:
    """Until ``proc`` made ``path``; ``proc`` exiting first, or hanging, fails the test."""
    idle = CpuIdle(proc)
    while not path.exists():
        assert proc.poll() is None, f"{proc.args[:3]} exited with {proc.returncode} before {path} appeared"
        assert not idle.hung(), f"{path} did not appear and {proc.args[:3]} used no CPU for {idle.idle_s:g} s"
        time.sleep(0.05)  # polling for the file, not a stand-in for it


def wait_guarded(proc: subprocess.Popen) -> tuple[int, str | None]:
    """``proc.communicate()`` under the guard: (exit code, stdout if piped); a hung ``proc`` is killed."""
    idle = CpuIdle(proc)
    while True:
        try:
            out, _ = proc.communicate(timeout=1.0)
            return proc.returncode, out
        except subprocess.TimeoutExpired:
            pass
        if idle.hung():
            proc.kill()
            proc.communicate()
            raise AssertionError(f"{proc.args[:3]} used no CPU for {idle.idle_s:g} s (hung)")


FAST_ACKS_PROFILE = Path(__file__).with_name("fastdds_test_writers.xml")


def fast_ack_environment(base: Mapping[str, str] = os.environ) -> dict[str, str]:
    """The environment of a test's own writer process that waits for acknowledgements: heartbeats every 50 ms,
    not 3 s (fastdds_test_writers.xml says why), under both Fast DDS variable names."""
    env = dict(base)
    env["FASTRTPS_DEFAULT_PROFILES_FILE"] = env["FASTDDS_DEFAULT_PROFILES_FILE"] = str(FAST_ACKS_PROFILE)
    return env
