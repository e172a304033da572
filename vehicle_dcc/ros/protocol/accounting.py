"""What the plant knows was published per step topic, for the orchestrator's comparison with the bag.

With a logger attached, the plant keeps per step topic the steps it knows went out: its own samples as
it sends them, and each corner's valve answer and telemetry as the answers come. An M-PID corner's answer
to step k applied the stroke reference of step k - L (the CAN timing, control/mpid.py), so it proves that
reference was published too, unless the corner flagged it lost; its last answer waited for the last L
references (the corner's closing handshake), so those count as well.
"""
from __future__ import annotations

from ... import topics as names
from ...recording.completeness import StepLog
from ...signals import FAULT_REFERENCE_LOST


class PublishedSteps:
    """``logs``: topic -> StepLog of every step topic; ``references_latency``: L, or None without M-PID."""

    def __init__(self, step_topics, corners, *, total_steps: int, references_latency: int | None) -> None:
        self.logs = {t: StepLog() for t in step_topics}
        self.total_steps = total_steps
        self.latency = references_latency
        self._answer_logs = [(self.logs.get(names.corner_valve_current(c)), self.logs.get(names.corner_telemetry(c)),
                              self.logs.get(names.corner_stroke_reference(c))) for c in corners]

    def sent(self, sent_topics, step: int) -> None:
        logs = self.logs
        for topic in sent_topics:
            logs[topic].add(step)

    def answered(self, index: int, step: int, faults: int) -> None:
        """Corner ``index`` answered step ``step`` with these fault flags."""
        valve, telemetry, reference = self._answer_logs[index]
        valve.add(step)
        telemetry.add(step)
        if self.latency is None:
            return
        source = step - self.latency
        if source >= 0 and not int(faults) & FAULT_REFERENCE_LOST:
            reference.add(source)
            if step == self.total_steps - 1:
                for k in range(source + 1, step + 1):
                    reference.add(k)

    def runs(self, resolve) -> dict:
        """Per topic that carried anything, its steps as runs, under ``resolve(topic)``'s name."""
        return {resolve(t): log.runs for t, log in self.logs.items() if log.runs}
