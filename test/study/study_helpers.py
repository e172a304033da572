"""Helpers the study tests hand to Dask workers (imported there by name, so not a test module)."""
from __future__ import annotations

import os
import signal
from pathlib import Path

from vehicle_dcc.sim.batch import empty_outcome, run_task


class KillOnce:
    """A run function that kills its own worker process (SIGKILL, as the OOM killer would) the first time
    it is given the run with key ``victim``; every later attempt, on any worker, runs normally. The
    marker file, created exclusively, says which attempt was the first and holds the killed pid."""

    def __init__(self, victim: str, marker: str) -> None:
        self.victim = victim
        self.marker = marker

    def __call__(self, task):
        if task.key == self.victim:
            try:
                fd = os.open(self.marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
            except FileExistsError:
                return run_task(task)
            os.write(fd, str(os.getpid()).encode())
            os.close(fd)
            os.kill(os.getpid(), signal.SIGKILL)
        return run_task(task)


def killed_pid(marker: str) -> int:
    return int(Path(marker).read_text())


class RaiseFor:
    """A run function that raises for the runs with a key in ``victims`` and runs every other one."""

    def __init__(self, victims) -> None:
        self.victims = frozenset(victims)

    def __call__(self, task):
        if task.key in self.victims:
            raise RuntimeError("planted failure")
        return run_task(task)


class KillAlways:
    """A run function that kills its worker process (SIGKILL) every time it is given the run ``victim``,
    appending the killed pid to ``marker`` first; every other run runs normally."""

    def __init__(self, victim: str, marker: str) -> None:
        self.victim = victim
        self.marker = marker

    def __call__(self, task):
        if task.key == self.victim:
            with open(self.marker, "a") as f:
                f.write(f"{os.getpid()}\n")
            os.kill(os.getpid(), signal.SIGKILL)
        return run_task(task)


class FixedRunTime:
    """run_task, with each outcome's ``run_time_s`` replaced by ``seconds``: the engine's automatic chunk
    sizes then follow from the run count alone, the same on any machine."""

    def __init__(self, seconds: float) -> None:
        self.seconds = seconds

    def __call__(self, task):
        outcome = run_task(task)
        outcome["run_time_s"] = self.seconds
        return outcome


def set_allowed_failures(value: int, dask_scheduler=None) -> int:
    """Run on the scheduler (client.run_on_scheduler): its allowed-failures becomes ``value``; the old one."""
    old = dask_scheduler.allowed_failures
    dask_scheduler.allowed_failures = value
    return old


class Instant:
    """A run function that runs nothing: an outcome with no metrics at once (the engine's own costs alone)."""

    def __call__(self, task):
        outcome = empty_outcome(task.key)
        outcome["run_time_s"] = 0.01
        return outcome
