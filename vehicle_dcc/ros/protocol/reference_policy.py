"""The reference policy of a servo corner: which stroke reference a step applies, and when it waits for one.

A servo corner follows the stroke references of the central node with the prototype's CAN timing: its
answer to step k applies the reference tagged k - L (L = ``latency_steps``, ``mpid.reference_latency_steps``),
computed from step k - L's IMU; steps k < L apply the nominal stroke at rest (``initial_reference``). This
object decides, for each step whose sensors are in, between three outcomes (:meth:`ReferencePolicy.reference_for`):

- **wait** (:data:`WAIT`): the reference due is not here and the central node is in the graph. The step is
  noted as waiting since the clock's now; the caller answers nothing and asks again when a reference comes
  (or the timeout gives up, below).
- **a reference**: the one due (through the bus model, ``link.use``), the initial one before step L, or,
  with ``late_reference = "hold"`` (real time), the newest one it has when the one due is late (counted in
  ``late_references``). A held reference older than ``reference_timeout_s`` is none.
- **None**: no reference (the law then holds the valve at null with FAULT_REFERENCE_LOST): the central
  node is gone, silent, or its held reference too old.

Handshakes: step 0 waits for the reference tagged 0 although it applies the initial one (the plant keeps
re-sending step 0 until the central node is in the loop), and with ``run_steps`` known the last step waits
for the reference tagged with it, never applied (the closing handshake: the plant then knows every
reference was sent). In ``hold`` neither the closing handshake nor a late reference is waited for.

The central-silent state: once a wait times out (:meth:`timed_out`, :meth:`go_silent`), later steps do not
wait for the central node (a SIGKILLed node stays in the graph until its DDS lease runs out) until a
reference is accepted again, or an authentic but stale one shows it is back and catching up.

Intake (:meth:`receive`): a duplicate (the same step, freshness and MAC re-sent) is dropped; SecOC
(``verifier``, bus/secoc.py) judges every other one against the newest sensor step; a rejected one is
flagged for the next answer (:attr:`rejected`, FAULT_REFERENCE_REJECTED). After an accepted one the caller
asks :meth:`is_handshake` and :meth:`due_later` which steps to try answering now.

Plain state only: no rclpy, no clock of its own (``clock`` is called for a wait's start, :meth:`timed_out`
takes the time), no I/O. The corner node (ros/nodes/corner_controller.py) wires it to its readers and
timers; test/ros/test_protocol_reference.py drives it with numbers.
"""
from __future__ import annotations

from typing import Callable

from ...bus.secoc import ACCEPTED, STALE
from ...control import initial_reference
from ...signals import StrokeReferenceSample

LATE_REFERENCE = ("wait", "hold")
LATE_REFERENCE_STEPS_KEPT = 1000  # the steps of the first this many held references go into the stats
DUPLICATE = "duplicate"


class _Wait:
    __slots__ = ()

    def __repr__(self) -> str:
        return "WAIT"


WAIT = _Wait()  # reference_for's "not yet": the step waits for its reference


class ReferencePolicy:
    """One servo corner's references: what each step applies, when it waits, what was late (module docstring).

    ``central_present()``: whether a central node is in the graph (a writer matched on the reference topic);
    asked only when a step would wait. ``link``: the bus model, ``link.use(source_step, reference)`` (None:
    none). ``verifier``: SecOC's ``check_values(step, stroke, rate, acceleration, freshness, mac, newest)``
    (None: authentication off). ``clock()``: seconds, for when a wait starts."""

    # What a corner without a reference policy reports in place of totals().
    NO_TOTALS = {"late_reference": None, "late_references": 0, "late_reference_steps": [],
                 "references_after_answer": 0, "newest_reference_step": None}

    def __init__(self, *, latency_steps: int, period_ns: int, reference_timeout_s: float, late_reference: str = "wait",
                 run_steps: int = 0, central_present: Callable[[], bool] = lambda: True, link=None, verifier=None,
                 clock: Callable[[], float] = lambda: 0.0, trace=None) -> None:
        if late_reference not in LATE_REFERENCE:
            raise ValueError(f"late_reference = {late_reference!r}: one of {', '.join(LATE_REFERENCE)}")
        self.latency = int(latency_steps)
        self.period_ns = period_ns
        self.reference_timeout_s = reference_timeout_s
        self._timeout_ns = reference_timeout_s * 1e9
        self.late_reference = late_reference
        self.hold_late = late_reference == "hold"
        self.run_steps = run_steps
        self._central_present = central_present
        self.link = link
        self.verifier = verifier
        self._clock = clock
        self._trace = trace
        self.references: dict[int, StrokeReferenceSample] = {}  # accepted, not yet done with, by their step
        self.waiting_since: dict[int, float] = {}  # steps waiting for their reference -> clock() at the start
        self.central_silent = False
        self.last_step = -1  # the last step answered (answered())
        self.newest_reference_step = -1  # the newest step of an accepted reference
        self.applied_reference: StrokeReferenceSample | None = None  # what the last answer applied
        self.rejected = False  # a reference was rejected since the last answer (the caller flags it and clears)
        self.came_back = False  # the last accepted reference ended the central-silent state
        self.late_references = 0
        self.late_reference_steps: list[int] = []
        self.references_after_answer = 0  # due references that came after their step was answered (hold)
        self._last_identity: tuple[int, int, bytes] | None = None

    # --- references in

    def receive(self, step: int, stroke: float, stroke_rate: float, stroke_acceleration: float, freshness: int,
                mac: bytes, newest_sensor_step: int) -> str:
        """Take one reference: ACCEPTED, DUPLICATE (dropped silently) or SecOC's verdict against it."""
        identity = (step, freshness, mac)
        if identity == self._last_identity:
            return DUPLICATE  # the central node re-sent the answer to a re-sent sample: not a replay
        if self.verifier is not None:
            # Fresh relative to the newest sensor step, not to the last step answered: in real time the sensors
            # run ahead of a corner that is behind. A reference may come before its step's sensor sample: hence
            # at least last_step + 1. The verifier judges the step it is applied at (its own + L), bus/secoc.py.
            verdict = self.verifier.check_values(step, stroke, stroke_rate, stroke_acceleration, freshness, mac,
                                                 max(newest_sensor_step, self.last_step + 1))
            if verdict == STALE and self.central_silent:
                # Authentic and fresh-countered, only too late: the central node is back (a restart, a stall) and
                # working through its backlog. Wait for it again, so the lockstep waits for it to catch up
                # instead of running ahead of it for ever (every later reference would be stale too).
                self.central_silent = False
            if verdict != ACCEPTED:
                self.rejected = True
                return verdict
        self._last_identity = identity
        self.came_back = self.central_silent
        self.central_silent = False
        self.references[step] = StrokeReferenceSample(step, stroke, stroke_rate, stroke_acceleration)
        if step > self.newest_reference_step:
            self.newest_reference_step = step
        return ACCEPTED

    def is_handshake(self, step: int) -> bool:
        """An accepted reference tagged ``step`` may complete the opening (step 0) or closing handshake."""
        return self.latency > 0 and (step == 0 or step + 1 == self.run_steps)

    def due_later(self, step: int) -> bool:
        """After an accepted reference tagged ``step`` (and its handshake): whether the step that applies it
        is still to answer (then try it). Else it came after that step was answered; with ``hold`` it is
        counted and kept, the newest one for a later step whose own reference is late."""
        if step + self.latency > self.last_step:
            return True
        if self.hold_late and step > 0:
            self.references_after_answer += 1
        return False

    # --- what a step applies

    def reference_for(self, step: int, give_up: bool = False):
        """What step ``step`` (its sensors in, not yet answered) applies: a reference, None (none), or WAIT.
        ``give_up``: its wait timed out, answer without the reference."""
        latency = self.latency
        source = step - latency  # the step whose IMU gave the reference this step applies
        references = self.references
        # At step 0 the reference tagged 0 is only the handshake; from step L on it is the one applied.
        reference = references.get(source if source > 0 else 0)
        last_step = latency > 0 and 0 < self.run_steps == step + 1
        missing = reference is None and (source >= 0 or step == 0)
        held = None
        if self.hold_late and step > 0 and (missing or last_step):
            # Real time: the plant does not wait, so neither does the corner. A late reference: the newest one
            # it has (as the prototype's CAN servo node holds its newest set-point), unless older than
            # reference_timeout_s (then none: the central node is silent). The closing handshake is not waited.
            if missing:
                held = self._newest_reference(source)
                if held is not None and (source - held.step) * self.period_ns > self._timeout_ns:
                    held = None
                missing = False
            last_step = False
        if missing or (last_step and step not in references):
            if not (give_up or self.central_silent or not self._central_present()):
                self.waiting_since.setdefault(step, self._clock())
                if self._trace is not None:
                    self._trace.add("refwait", step)
                return WAIT
        if held is not None:
            reference = held  # already through the bus model when applied (or, newer, through SecOC)
            self.late_references += 1
            if len(self.late_reference_steps) < LATE_REFERENCE_STEPS_KEPT:
                self.late_reference_steps.append(step)
            if self._trace is not None:
                self._trace.add("held", step, held.step)
        elif source < 0:
            reference = initial_reference(step)
        elif self.link is not None:
            # The bus impairment counts in the sender's cycles: the reference was sent in cycle `source`.
            reference = self.link.use(source, reference)
        self.applied_reference = reference
        return reference

    def _newest_reference(self, source: int) -> StrokeReferenceSample | None:
        """The newest accepted reference tagged at most ``source``, else the one the last answer applied; None
        before the first (a step with nothing to hold waits)."""
        older = [k for k in self.references if k <= source]
        if older:
            return self.references[max(older)]
        return self.applied_reference

    def answered(self, step: int) -> None:
        """Step ``step`` was answered: its wait and every reference it and earlier steps applied are done with."""
        self.last_step = step
        waiting = self.waiting_since
        if waiting:
            waiting.pop(step, None)
            for old in [k for k in waiting if k < step]:
                del waiting[old]
        references = self.references
        if references:
            done = step - self.latency
            for old in [k for k in references if k <= done]:
                del references[old]

    def totals(self) -> dict:
        """What it counted, for the corner's stats (newest_reference_step: what a restarted central node's hold
        waits for, ros/watch.wait_for_restarted)."""
        return {"late_reference": self.late_reference, "late_references": self.late_references,
                "late_reference_steps": self.late_reference_steps,
                "references_after_answer": self.references_after_answer,
                "newest_reference_step": self.newest_reference_step}

    # --- the reference timeout

    def timed_out(self, now: float) -> list[int]:
        """The waiting steps whose wait reached ``reference_timeout_s`` at ``now`` (answer each with give_up)."""
        timeout = self.reference_timeout_s
        return [step for step, since in self.waiting_since.items() if now - since >= timeout]

    def go_silent(self) -> bool:
        """The central node counts as silent from now on (a wait timed out); True if it was not before."""
        was = self.central_silent
        self.central_silent = True
        return not was
