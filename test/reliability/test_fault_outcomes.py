"""Each fault of the campaign, by its outcome in the record, not only that its run went through.

One short lockstep run per case (vehicle_dcc.reliability.campaign.run_case), with the production step
timeout (5 s: a corner that is only starved by load never counts as lost) and fault parameters that
leave no room for load to change the outcome:

- kill_corner (``kill:l1@1.2+0.5``): the kill lands before step K = 300 and the restart before step
  R = 425, both simulated (reliability.faults); the plant holds at each until the orchestrator is done,
  and at R until it has heard the new process itself (nodes.holds).
- drop_sensor (``drop:l1@1.2``): l1 gets no sample from step 300 to the end.
- delay_corner / delay_central (``delay:...@1.2+300``): the late answer is held back 300 s of wall time,
  far past the rest of the run, so the late node is out from its step to the end at any load (with the
  default 2 x step_timeout_s = 10 s it comes back, or not, depending on how fast the last 1.8 s ran).
"""
from dataclasses import replace

import numpy as np
import pytest

from vehicle_dcc import topics
from vehicle_dcc.model.scenarios import load_scenario
from vehicle_dcc.params import load_config
from vehicle_dcc.reliability.campaign import CASES, CampaignSettings, run_case
from vehicle_dcc.reliability.faults import fault_step, parse_fault, restart_step
from vehicle_dcc.ros.orchestrate import run_ros
from vehicle_dcc.signals import FAULT_REFERENCE_LOST
from vehicle_dcc.sim.engine import run_inproc

DURATION_S, FAULT_S, RESTART_S, DELAY_S = 3.0, 1.2, 0.5, 300.0
OUTCOME_CASES = {"kill_corner": "dcc", "drop_sensor": "dcc", "delay_corner": "dcc", "delay_central": "mpid"}


@pytest.fixture(scope="module")
def outcomes(tmp_path_factory):
    """``outcomes(name)``: (config, campaign entry, RunResult) of one case, each run once per module when first
    asked for (so ``-k`` runs only the cases it selects)."""
    config = load_config()
    scenario = replace(load_scenario("convex10"), duration_s=DURATION_S)
    settings = CampaignSettings(scenario=scenario, fault_time_s=FAULT_S, restart_after_s=RESTART_S, step_timeout_s=5.0,
                                delay_s=DELAY_S, cases=tuple(OUTCOME_CASES))
    work = tmp_path_factory.mktemp("outcomes")
    done: dict = {}

    def outcome(name: str):
        if name not in done:
            results = []

            def run_graph(*args, **kwargs):
                results.append(run_ros(*args, **kwargs))
                return results[-1]

            case = next(c for c in CASES if c.name == name)
            entry = run_case(config, settings, OUTCOME_CASES[name], case, work, run_graph=run_graph)
            done[name] = (entry, results[0])
        return (config, *done[name])

    return outcome


def test_a_restart_lands_r_simulated_seconds_after_its_kill_and_never_on_the_kill_s_step():
    period = 0.004
    assert restart_step(parse_fault("kill:l1@1.2+0.5", 3), period) == 425
    assert restart_step(parse_fault("kill:logger@1.2+0.001", 3), period) == 301  # R under a step: the next one
    assert restart_step(parse_fault("kill:l1@0+0", 3), period) == 2  # a kill lands on step 1 at the earliest
    assert restart_step(parse_fault("kill:l1@1.2", 3), period) is None
    assert restart_step(parse_fault("delay:l1@1.2+0.5", 3), period) is None


def _steps(config) -> tuple[int, int, int]:
    period = config.simulation.control_period_s
    spec = parse_fault(f"kill:l1@{FAULT_S}+{RESTART_S}", config.axles)
    return fault_step(FAULT_S, period), restart_step(spec, period), round(DURATION_S / period)


def _nothing_lost(entry, result, steps):
    """Every step the plant ran is in its record and in the bag. Once each, but for a corner's sensor watchdog:
    it repeats the step it last answered with a null command (reliability.md), so a corner's valve current and
    telemetry may hold a step twice, once per trip; nothing else may."""
    assert result.extra["completed"] is True and result.steps == steps
    assert np.array_equal(np.round(result.record.signals["time_s"] / result.control_period_s), np.arange(steps))
    check = entry["recording"]["check"]
    assert check["missing"] == {}, check
    for topic, repeated in check["repeated"].items():
        assert topic.endswith(("/valve_current", "/telemetry")), check
        assert repeated["count"] <= entry["corners"][topic.split("/")[-2]]["watchdog_trips"], check
    assert entry["recording"]["plant_steps"] == steps and entry["recording"]["missing_plant_steps"] == 0


def _untouched(config, result, corner):
    others = [i for i, c in enumerate(config.vehicle.geometry.ids) if c != corner]
    assert not np.any(result.record.signals["fallback"][:, others])
    assert not np.any(result.record.signals["faults"][:, others])


def test_a_killed_corner_is_out_from_its_kill_to_its_restart_and_back_after_it(outcomes):
    config, entry, result = outcomes("kill_corner")
    kill, restart, steps = _steps(config)
    assert (kill, restart) == (300, 425)
    events = result.extra["faults"]
    killed = [e for e in events if e["kind"] == "killed"]
    restarted = [e for e in events if e["kind"] == "restarted"]
    # the process is gone (reaped, SIGKILL) before step K; a new one is up before step R, both held there
    assert [(e["where"], e["step"], e["held"], e["returncode"]) for e in killed] == [("l1", kill, True, -9)]
    assert [(e["where"], e["step"], e["held"]) for e in restarted] == [("l1", restart, True)]
    assert restarted[0]["pid"] != killed[0]["pid"]
    assert restarted[0]["detail"].endswith(f"up before step {restart}"), restarted[0]["detail"]
    # the plant lost l1 at step K, told by the orchestrator's word in the hold (nodes.holds: corner_kills) ...
    lost = [e for e in events if e["kind"] in ("timeout", "corner_lost")]
    assert [(e["where"], e["kind"], e["step"]) for e in lost] == [("l1", "corner_lost", kill)]
    # ... and took it back in the hold before R, once it had heard (and named) the new process itself
    back = [e for e in events if e["kind"] == "recovered"]
    assert [(e["where"], e["step"]) for e in back] == [("l1", restart)]
    l1 = config.vehicle.geometry.ids.index("l1")
    signals = result.record.signals
    fallback, current = signals["fallback"][:, l1], signals["current_a"][:, l1]
    assert not np.any(fallback[:kill])
    assert np.all(fallback[kill:restart]) and np.all(current[kill:restart] == 0.0)  # the whole outage: R sim s
    # from R on every step is its law's: no fallback, no fault (a nameless new writer would be FOREIGN)
    assert not np.any(fallback[restart:]) and not np.any(signals["faults"][restart:, l1])
    assert np.all(current[restart:] != 0.0)
    assert entry["corners"]["l1"]["fallback_steps"] == restart - kill
    assert entry["corners"]["l1"]["first_fallback_step"] == kill
    _untouched(config, result, "l1")
    _nothing_lost(entry, result, steps)
    # up to the kill the run is the fault-free one, bit for bit
    inproc = run_inproc(config, replace(load_scenario("convex10"), duration_s=DURATION_S), "dcc").record
    for key in ("stroke_m", "cap_pressure_pa", "current_a", "body_accel_m_s2"):
        assert np.array_equal(result.record.signals[key][:kill], inproc.signals[key][:kill]), key


def test_a_dropped_sensor_stream_times_its_corner_out_to_the_end_and_nothing_else(outcomes):
    config, entry, result = outcomes("drop_sensor")
    kill, _, steps = _steps(config)
    events = [(e["kind"], e["where"], e.get("step")) for e in result.extra["faults"]]
    assert events == [("timeout", "l1", kill)]  # no sample, so no answer; never back, nothing else reported
    l1 = config.vehicle.geometry.ids.index("l1")
    fallback = result.record.signals["fallback"][:, l1]
    assert not np.any(fallback[:kill]) and np.all(fallback[kill:])
    assert np.all(result.record.signals["current_a"][kill:, l1] == 0.0)
    assert entry["corners"]["l1"]["fallback_steps"] == steps - kill
    # l1's sensor watchdog fired once (no sample ever came back to re-arm it), repeating its answer to step K - 1
    # with a null command, which the bag holds next to the real one
    assert entry["corners"]["l1"]["watchdog_trips"] == 1
    repeated = entry["recording"]["check"]["repeated"]
    for topic in (topics.corner_valve_current("l1"), topics.corner_telemetry("l1")):
        assert repeated[topics.resolve(topic)] == {"count": 1, "steps": [kill - 1]}, repeated
    _untouched(config, result, "l1")
    _nothing_lost(entry, result, steps)


def test_a_delayed_corner_is_timed_out_and_its_late_answer_ignored(outcomes):
    config, entry, result = outcomes("delay_corner")
    assert entry["fault"] == f"delay:l1@{FAULT_S:g}+{DELAY_S:g}"
    kill, _, steps = _steps(config)
    # the plant waited step_timeout_s for l1's answer to step K, then went on without it; the answer, 300 s
    # late, never came inside the run, so l1 never answered a step the plant still had open
    events = [(e["kind"], e["where"], e.get("step")) for e in result.extra["faults"]]
    assert events == [("timeout", "l1", kill)]
    l1 = config.vehicle.geometry.ids.index("l1")
    fallback = result.record.signals["fallback"][:, l1]
    assert not np.any(fallback[:kill]) and np.all(fallback[kill:])
    assert np.all(result.record.signals["current_a"][kill:, l1] == 0.0)
    assert entry["fallback_engaged"]["steps"] == 0  # engaged at the delayed step itself
    _untouched(config, result, "l1")
    _nothing_lost(entry, result, steps)


def test_delayed_central_references_put_every_corner_on_reference_lost_from_the_step_they_were_due(outcomes):
    config, entry, result = outcomes("delay_central")
    kill, _, steps = _steps(config)
    due = kill + config.mpid.reference_latency_steps  # the step that applies the references of step K
    # the corners gave up on the reference (reference_timeout_s < step_timeout_s) and answered null in time:
    # the plant lost nobody
    assert [e for e in result.extra["faults"] if e["kind"] in ("timeout", "corner_lost")] == []
    signals = result.record.signals
    assert not np.any(signals["fallback"][:due]) and not np.any(signals["faults"][:due])
    assert np.all(signals["fallback"][due:]) and np.all(signals["current_a"][due:] == 0.0)
    assert np.all(signals["faults"][due:] == FAULT_REFERENCE_LOST)
    for corner, c in entry["corners"].items():
        assert c["first_fallback_step"] == due and c["fallback_steps"] == steps - due, corner
        assert c["faults"] == ["ref_lost"], corner
        # every reference before the delayed one was accepted; nothing was forged or replayed
        refs = c["references"]
        assert refs["forged"] == 0 and refs["replayed"] == 0 and refs["accepted"] >= kill, (corner, refs)
    _nothing_lost(entry, result, steps)
