"""The plant's phase marks and the run summary it writes beside the run record (``result_path`` + ``.json``).

The run's phases are marked with (wall, CPU, step) at their boundaries: ``start``, ``graph`` (every reader
and writer matched), ``step1`` (step 0 answered), ``end``, and in lockstep ``logger_done`` (the logger has
written every step) and ``acked`` (every reliable reader acknowledged). :class:`PhaseMarks` turns them into
the summary's ``phases``: where the wall and CPU time went, start-up apart from the steady stepping.
"""
from __future__ import annotations


class PhaseMarks:
    def __init__(self) -> None:
        self.marks: dict[str, tuple[float, float, int]] = {}

    def mark(self, name: str, wall: float, cpu: float, step: int) -> None:
        self.marks[name] = (wall, cpu, step)

    def phases(self) -> dict:
        m = self.marks
        out: dict = {}
        if "start" in m and "graph" in m:
            out["graph_wait_s"] = m["graph"][0] - m["start"][0]
        if "graph" in m and "step1" in m:
            out["first_step_s"] = m["step1"][0] - m["graph"][0]
        if "step1" in m and "end" in m:
            steps = m["end"][2] - m["step1"][2]
            out["steady_steps"] = steps
            out["steady_wall_s"] = m["end"][0] - m["step1"][0]
            out["steady_cpu_per_step_s"] = (m["end"][1] - m["step1"][1]) / steps if steps else None
        if "end" in m and "logger_done" in m:
            out["final_logger_wait_s"] = m["logger_done"][0] - m["end"][0]
        if "logger_done" in m and "acked" in m:
            out["final_ack_wait_s"] = m["acked"][0] - m["logger_done"][0]
        if "start" in m and "end" in m:
            out["cpu_s"] = m["end"][1] - m["start"][1]
        return out


def run_summary(*, steps: int, completed: bool, wall_time_s: float, timing: str, phases: dict, faults: list,
                lockstep: dict | None, published: dict | None, realtime: dict | None) -> dict:
    """The summary's sections, in the order the orchestrator and the tests read them."""
    return {"steps": steps, "completed": completed, "wall_time_s": wall_time_s, "timing": timing, "phases": phases,
            "faults": faults, "lockstep": lockstep, "published": published, "realtime": realtime}


def plant_summary(*, steps: int, completed: bool, wall_time_s: float, timing: str, phases: dict, faults: list,
                  clock, logger, answers, holds_held: list, step_timeout_s: float, published: dict | None,
                  period_ns: int) -> dict:
    """The plant's summary from its protocol objects: ``clock`` (lockstep.LockstepTiming or
    realtime_clock.RealtimeClock), ``logger`` (logger_pacing.LoggerPacing), ``answers`` (answers.AnswerTable).
    ``published``: per step topic the steps the plant knows were published, None without a logger."""
    return run_summary(
        steps=steps, completed=completed, wall_time_s=wall_time_s, timing=timing, phases=phases, faults=faults,
        lockstep=None if clock.realtime else {
            "step_timeout_s": step_timeout_s,
            "longest_answer_wait_s": clock.longest_wait_s,
            "longest_answer_wait_step": clock.longest_wait_step,
            "longest_logger_wait_s": logger.longest_wait_s,
            # the holds for process faults (nodes.holds): wall time inside the steady phase, not stepping
            "fault_holds": holds_held},
        published=published,
        realtime=None if not clock.realtime else clock.summary(
            steps=steps, period_ns=period_ns, lost_after=answers.lost_after_steps, late_answers=answers.late_answers))
