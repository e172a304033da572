"""An opt-in timing trace of a node's control path, for finding out why a real-time step missed.

Off unless ``VEHICLE_DCC_TRACE_DIR`` names a directory (the orchestrator passes its environment to every
node). Then each node keeps one tuple per event in memory, ``(time.monotonic(), event, *values)`` (one
clock for every process of the machine, so the plant's, the corners' and the M-PID node's events line up
with each other and with tools/diagnostics/host_stalls.py's stalls), and writes them as JSON lines to
``<dir>/trace_<node>.json`` when it closes. Nothing is written while the node runs: a write on the
control thread is what cost a corner nine deadlines once (nodes.common.FileWriter). When the trace is
off, :func:`open_trace` returns None and a node's hot path pays one ``is not None`` test per event.
"""
from __future__ import annotations

import gc
import json
import os
import time
from pathlib import Path

TRACE_ENV = "VEHICLE_DCC_TRACE_DIR"


class Trace:
    """Events of one node, kept in memory and written once at :meth:`close`."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.events: list[tuple] = []
        self.now = time.monotonic
        # The garbage collector's passes too ("gc", "start"/"stop", generation): a full collection stops
        # the node's Python thread, and the trace is itself a growing list of long-lived objects.
        gc.callbacks.append(self._on_gc)

    def _on_gc(self, phase: str, info: dict) -> None:
        self.events.append((self.now(), "gc", phase, info.get("generation")))

    def add(self, *event) -> None:
        self.events.append((self.now(), *event))

    def close(self) -> None:
        if self._on_gc in gc.callbacks:
            gc.callbacks.remove(self._on_gc)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with open(self.path, "w") as f:
            for event in self.events:
                f.write(json.dumps(event) + "\n")


def open_trace(node_name: str) -> Trace | None:
    """The node's trace if ``VEHICLE_DCC_TRACE_DIR`` is set, else None."""
    directory = os.environ.get(TRACE_ENV, "")
    return Trace(Path(directory) / f"trace_{node_name}.json") if directory else None
