"""Helpers the study tests hand to Dask workers (imported there by name, so not a test module)."""
from __future__ import annotations

import os
import signal
from pathlib import Path

from vehicle_dcc.sim.batch import run_task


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
