"""Running the model in one process: the engine, the run record both engines share, and metrics.

- :mod:`.engine`: :func:`run_inproc` (HPS, M-PID, DCC), :func:`run_ideal`, :class:`RunRecord`,
  :class:`RunRecorder` (the record the ROS plant node writes too);
- :mod:`.metrics`: :func:`compute_metrics`, the paper's Tables 2 and 3 measures;
- :mod:`.comfort`: ISO 2631-1 W_k weighting, weighted RMS and VDV;
- :mod:`.servo_bench`: the standing truck's stroke-servo sine and sweep bench.
"""
from .engine import CONTROLLERS, RunRecord, RunRecorder, RunResult, run_ideal, run_inproc
from .metrics import compute_metrics

__all__ = ["CONTROLLERS", "RunRecord", "RunRecorder", "RunResult", "compute_metrics", "run_ideal", "run_inproc"]
