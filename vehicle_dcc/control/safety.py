"""The last line before a valve: one output guard around every corner law, in both engines and the node.

A law may overflow on absurd but finite input (a stroke rate near 1e308 m/s) and return a non-finite
current. :class:`SafeCornerLaw` turns that into valve null with ``fallback`` and ``FAULT_NONFINITE_INPUT``,
whichever law it wraps (the built-in laws hold their own null on such input too; a user's law need
not). The ROS corner node adds its own reasons to command null (a foreign publisher on its topics) or
to flag a step (a rejected reference) through :meth:`SafeCornerLaw.hold_null` and :meth:`SafeCornerLaw.flag`,
so every override of a law's output is made here, in one place.

The compiled in-process loop (sim/compiled_loop.py) runs the built-in law's kernel, whose own guard is the
same rule (control/cascade.py); it is the only path that does not call this wrapper.
"""
from __future__ import annotations

import math

from ..signals import FAULT_NONFINITE_INPUT, CornerCommand, MODE_DCC

_isfinite = math.isfinite

# The CornerCommand fields a corner law leaves in its attributes after each update (the law protocol).
TELEMETRY_FIELDS = ("actuator_force_n", "force_error_n", "stroke_reference_m", "stroke_reference_rate_m_s",
                    "sliding_variable", "disturbance_estimate")


class SafeCornerLaw:
    """A corner law behind the output guard: the same interface, its command guarded.

    ``update_values`` returns the guarded current; ``current_a``, ``saturated``, ``fallback`` and ``faults``
    are the guarded command, the telemetry fields are the law's. Any other attribute (``corner``,
    ``force_loop``, ``set_impedance_gains`` ...) is the wrapped law's.
    """

    __slots__ = ("law", "current_a", "saturated", "fallback", "faults", "mode_code")

    def __init__(self, law, mode_code: int = MODE_DCC) -> None:
        self.law = law
        self.mode_code = int(mode_code)
        self.current_a, self.saturated, self.fallback, self.faults = 0.0, False, False, 0

    def update_values(self, step: int, cap_pressure_pa: float, rod_pressure_pa: float, stroke_m: float,
                      stroke_rate_m_s: float, reference=None) -> float:
        law = self.law
        current = law.update_values(step, cap_pressure_pa, rod_pressure_pa, stroke_m, stroke_rate_m_s, reference)
        if _isfinite(current):
            self.current_a, self.saturated, self.fallback, self.faults = \
                current, law.saturated, law.fallback, law.faults
            return current
        self.current_a, self.saturated, self.fallback, self.faults = \
            0.0, False, True, law.faults | FAULT_NONFINITE_INPUT
        return 0.0

    def update(self, m, reference=None) -> CornerCommand:
        """:meth:`update_values` on a :class:`~vehicle_dcc.signals.CornerMeasurement`, as a CornerCommand."""
        self.update_values(m.step, m.cap_pressure_pa, m.rod_pressure_pa, m.stroke_m, m.stroke_rate_m_s, reference)
        return self.command(m.step)

    def command(self, step: int) -> CornerCommand:
        """The last update's guarded command with the law's telemetry."""
        law = self.law
        return CornerCommand(step, self.current_a, self.saturated, self.fallback, self.mode_code,
                             law.actuator_force_n, law.force_error_n, law.stroke_reference_m,
                             law.stroke_reference_rate_m_s, law.sliding_variable, law.disturbance_estimate,
                             self.faults)

    def flag(self, faults: int) -> None:
        """Add fault bits to this step's command (the node: a reference it rejected)."""
        self.faults |= faults

    def hold_null(self, faults: int) -> None:
        """This step's valve to null, with fallback and the fault bits (the node: a foreign publisher)."""
        self.current_a, self.saturated, self.fallback = 0.0, False, True
        self.faults |= faults

    def warm_up(self) -> None:
        warm = getattr(self.law, "warm_up", None)
        if warm is not None:
            warm()

    # The telemetry fields are the law's own: read through, so the recorder's attrgetter sees them here.
    actuator_force_n = property(lambda self: self.law.actuator_force_n)
    force_error_n = property(lambda self: self.law.force_error_n)
    stroke_reference_m = property(lambda self: self.law.stroke_reference_m)
    stroke_reference_rate_m_s = property(lambda self: self.law.stroke_reference_rate_m_s)
    sliding_variable = property(lambda self: self.law.sliding_variable)
    disturbance_estimate = property(lambda self: self.law.disturbance_estimate)

    def __getattr__(self, name: str):
        # Only reached for names this class does not define: the wrapped law's own attributes.
        return getattr(object.__getattribute__(self, "law"), name)
