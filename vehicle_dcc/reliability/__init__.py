"""Faults: what can be injected into a run, and the campaign that injects each against both architectures.

- :mod:`.faults`: ``KIND:TARGET@TIME`` specs (:func:`parse_faults`), used by the orchestrator and plant;
- :mod:`.campaign`: :func:`run_campaign`, every fault kind on HPS/M-PID/DCC runs side by side. It runs
  the graph through the ``run_graph`` callable it is given (commands.faults passes ``ros.run_ros``),
  so this package stays below ``ros``.
"""
from .faults import FaultSpec, fault_step, parse_fault, parse_faults

__all__ = ["FaultSpec", "fault_step", "parse_fault", "parse_faults"]
