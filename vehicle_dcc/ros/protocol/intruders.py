"""The intruder guard: a corner whose valve topic has a foreign publisher is held at null at once.

The node's graph query (nodes.common.PublisherGuard) names the foreign publishers of each corner's valve
topic; :class:`IntruderGuard` turns them into the commands the lockstep applies. While a corner's topic
has a foreign publisher its valve is at null with FAULT_FOREIGN_PUBLISHER, whatever came on it. The
fault is reported once per intrusion, as soon as the graph has named the intruder (a freshly matched
writer is nameless for a moment) or after ``name_wait_steps`` steps without a name.
"""
from __future__ import annotations

from dataclasses import replace

from ...signals import FAULT_FOREIGN_PUBLISHER
from .answers import applied_command, null_command

UNKNOWN_NODE_NAME = "_NODE_NAME_UNKNOWN_"  # what the graph says of a writer it has not yet named
FOREIGN_NAME_WAIT_STEPS = 250


class IntruderGuard:
    """Per corner: clean, or intruded (steps so far, reported or not). ``lookups[i]()`` returns the foreign
    publishers on corner i's valve topic now (an empty list: none)."""

    def __init__(self, lookups, *, name_wait_steps: int = FOREIGN_NAME_WAIT_STEPS) -> None:
        self.lookups = list(lookups)
        self.name_wait_steps = name_wait_steps
        self.steps = [0] * len(self.lookups)
        self.reported = [False] * len(self.lookups)
        self.to_report: list[tuple[int, list[str]]] = []  # (corner, intruders) to report, filled by commands()

    def commands(self, step: int, answers) -> list:
        """The commands applied at ``step`` from ``answers`` (None: no answer, the valve at null)."""
        commands = []
        for i, answer in enumerate(answers):
            foreign = self.lookups[i]()
            if foreign:
                self.steps[i] += 1
                named = any(UNKNOWN_NODE_NAME not in f for f in foreign)
                if not self.reported[i] and (named or self.steps[i] > self.name_wait_steps):
                    self.to_report.append((i, foreign))
                    self.reported[i] = True
                commands.append(replace(null_command(step), faults=FAULT_FOREIGN_PUBLISHER))
                continue
            self.reported[i] = False
            self.steps[i] = 0
            commands.append(applied_command(answer) if answer is not None else null_command(step))
        return commands

    def take_reports(self) -> list[tuple[int, list[str]]]:
        """The intrusions to report since the last call: (corner, its foreign publishers)."""
        if not self.to_report:
            return ()
        reports, self.to_report = self.to_report, []
        return reports
