"""The lockstep plant's holds for process faults, the plant node's side of :mod:`vehicle_dcc.ros.nodes.holds`.

Before the samples of a hold's step K, :meth:`PlantHolds.hold_before` records step K - 1, holds until the
orchestrator's word (``FaultHolds.hold``, re-sending step K - 1's samples meanwhile), then holds the corners
killed there at null at once, and takes those restarted there back once they answered
(``protocol.answers.Rejoin``, run by the node's one wait loop). Faults go to the node's fault report.
"""
from __future__ import annotations

from ..protocol.answers import Rejoin
from ..protocol.lockstep import KEEPALIVE_S
from ..protocol.timing import TIMED_OUT
from .holds import FaultHolds, declare_corner_kills, declare_corner_restarts, declare_hold_steps


class PlantHolds(FaultHolds):
    """The plant's ``hold_at_steps`` (refused in real time), ``corner_kills`` and ``corner_restarts``."""

    def __init__(self, node, timing: str, corners, *, timeout_s: float) -> None:
        steps = declare_hold_steps(node, timing)
        super().__init__(node, steps, timeout_s=timeout_s)
        self.kills = declare_corner_kills(node, steps, corners)
        self.restarts = declare_corner_restarts(node, steps, corners)

    def hold_before(self, step: int, executor, node) -> None:
        """Before ``step``'s samples, until the orchestrator carried out its process faults. ``node``: the
        PlantSimNode (its record, outputs, answers, one wait loop ``_wait`` and fault report ``_fault``)."""
        node.record.write()  # step - 1's row first, so a plant killed here has it on disk
        outputs = node.outputs
        self.hold(step, executor, keepalive=outputs.resend, keepalive_s=KEEPALIVE_S,
                  announce=lambda: outputs.announce(step))
        for i in self.kills.get(step, ()):
            if node.answers.lose(i):
                node._fault("corner_lost", node.corners[i], f"its controller was killed in the hold before step {step} "
                            "(the orchestrator's word); valve held at null")
        if step in self.restarts:
            self._take_back_restarted(step, executor, node)

    def _take_back_restarted(self, step: int, executor, node) -> None:
        """In the hold before ``step``: take the corners restarted there back (protocol.answers.Rejoin)."""
        answers = node.answers
        rejoin = Rejoin(answers, self.restarts[step], node.inputs.has_foreign_writer,
                        timeout_s=self.timeout_s, keepalive_s=KEEPALIVE_S)
        try:
            if node._wait(executor, rejoin) & TIMED_OUT:
                for i in rejoin.pending():
                    node._fault("restart_unanswered", node.corners[i],
                                f"its restarted controller did not answer, or was not named in the graph, in the "
                                f"hold before step {step} within {self.timeout_s} s")
            for i in answers.end_rejoin():
                node._fault("recovered", node.corners[i], f"its restarted controller answered in the hold before "
                            f"step {step}; its law is back in control from that step")
        finally:
            answers.begin_rejoin(())
