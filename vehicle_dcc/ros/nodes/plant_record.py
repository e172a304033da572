"""The plant node's run record: each step's row and applied commands, to disk and as ``/plant/state``.

:class:`PlantRecord` keeps step k's row until the node writes it (:meth:`PlantRecord.write`), so a lockstep
plant can send step k + 1's samples first. Each row goes into the run record (``sim.engine.RunRecorder``,
the in-process engine's ``add_vector``) in blocks on disk, and, with a logger, out as ``/plant/state``.
"""
from __future__ import annotations

from pathlib import Path

from ...recording import plant_state
from ...sim.engine import RunRecorder
from .common import step_stamp

RECORD_BLOCK_STEPS = 250  # run-record rows held in memory before they go to disk (1 s at 4 ms)


class PlantRecord:
    """``result_path``: the record goes to its ``.npz`` (none: no record). ``state_pub``: the node's
    ``/plant/state`` publisher or None, ``state_log``: its protocol.accounting log of published steps."""

    def __init__(self, plant, corners, *, control_period_s: float, period_ns: int, result_path: str,
                 state_pub, state_log) -> None:
        self.plant, self.corners, self.period_ns, self.result_path = plant, corners, period_ns, result_path
        self.state_pub, self.state_log = state_pub, state_log
        self.recorder = RunRecorder(corners, control_period_s, capacity=RECORD_BLOCK_STEPS,
                                    spill_to=result_path) if result_path else None
        self._unrecorded = None

    def keep(self, commands) -> None:
        """Step k's log row (a copy: the plant moves on) and applied commands, for :meth:`write`."""
        self._unrecorded = (self.plant.step, self.plant.log_vector().copy(), commands)

    def write(self) -> None:
        """Write the held step into the run record (the in-process engine's add_vector) and as /plant/state."""
        if self._unrecorded is None:
            return
        k, vector, commands = self._unrecorded
        self._unrecorded = None
        if self.recorder is not None:
            self.recorder.add_vector(vector, self.plant.row_layout, commands)
        if self.state_pub is not None:
            row = {key: vector[offset] if width == 0 else vector[offset:offset + width]
                   for key, offset, width in self.plant.row_layout}
            # the log_row() of step k from its row vector, packed (recording.plant_state): 14 us against 80 as an object
            self.state_pub.publish(plant_state.pack(k, step_stamp(k, self.period_ns), row, commands, self.corners))
            self.state_log.add(k)

    def save(self) -> Path | None:
        """The run's end: the record to ``result_path`` + ``.npz``. Returns that path, None without a record."""
        if self._unrecorded is not None and self.recorder is not None:
            # a run cut short (an error inside a step): its last integrated step still belongs to the record
            self.recorder.add_vector(self._unrecorded[1], self.plant.row_layout, self._unrecorded[2])
            self._unrecorded = None
        if not self.recorder:  # none, or nothing in it
            return None
        path = Path(self.result_path)
        path.parent.mkdir(parents=True, exist_ok=True)
        self.recorder.finish().save_npz(path.with_suffix(".npz"))
        self.recorder.discard_spill()
        return path
