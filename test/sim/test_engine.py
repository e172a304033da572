"""The in-process engine, the metrics and the commands: finite, bounded, deterministic, clear errors."""
from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys

import numpy as np
import pytest
from proc_guard import run_guarded

from vehicle_dcc.errors import ConfigError
from vehicle_dcc.model.scenarios import list_scenarios, load_scenario
from vehicle_dcc.params import load_config
from vehicle_dcc.signals import StrokeReferenceSample
from vehicle_dcc.sim.engine import CONTROLLERS, RunRecorder, run_inproc

CFG = load_config()


@pytest.fixture(scope="module")
def default():
    """The built-in (recommended) controllers."""
    return CFG


@pytest.fixture(scope="module")
def paper():
    from pathlib import Path  # noqa: PLC0415

    return load_config(Path(__file__).resolve().parents[2] / "config" / "paper_simulation.yaml")


def short(name: str, seconds: float = 6.0):
    """A built-in scenario cut to ``seconds`` (long enough for every wheel to cross the obstacles at 7 km/h)."""
    scenario = load_scenario(name)
    return dataclasses.replace(scenario, duration_s=min(scenario.duration_s, seconds))


@pytest.mark.parametrize("scenario", list_scenarios())
@pytest.mark.parametrize("which", ["default", "paper"])
def test_every_controller_stays_finite_and_inside_the_current_limit(scenario, which, paper):
    config = CFG if which == "default" else paper
    for controller in CONTROLLERS:
        result = run_inproc(config, short(scenario), controller)
        signals = result.record.signals
        for key, values in signals.items():
            assert np.all(np.isfinite(values)), f"{controller} {scenario}: {key} not finite"
        assert np.max(np.abs(signals["current_a"])) <= config.actuator.rated_current_a
        if controller == "hps":
            assert np.all(signals["current_a"] == 0.0)
        m = result.metrics
        assert all(math.isfinite(v) for v in m["actuator_force_ptp_n"].values())


def test_reruns_give_identical_metrics(default):
    scenario = short("convex10", 4.0)
    for controller in ("mpid", "dcc"):
        a = run_inproc(default, scenario, controller).to_json()
        b = run_inproc(default, scenario, controller).to_json()
        assert a["metrics"] == b["metrics"]
        assert a["steps"] == 1000 and a["sim_time_s"] == pytest.approx(4.0)


def test_metrics_of_a_known_record():
    """The metrics are plain PTP/RMS of the logged signals: check on a hand-made record."""
    recorder = RunRecorder(("l1", "r1", "l2", "r2"), 0.004)
    for k in range(4):
        a = (-1.0) ** k  # +-1 m/s^2: PTP 2, RMS 1
        recorder.add({"time_s": k * 0.004, "heave_m": 0.01 * k, "pitch_rad": math.radians(k), "roll_rad": 0.0,
                      "body_accel_m_s2": a, "actuator_force_n": np.full(4, 1000.0 * k),
                      "tire_force_n": np.full(4, 5.0), "stroke_m": np.arange(4) * k}, None)
    from vehicle_dcc.sim.metrics import compute_metrics  # noqa: PLC0415

    m = compute_metrics(recorder.finish())
    assert m["body_accel_ptp"] == 2.0 and m["body_accel_rms"] == 1.0
    assert m["pitch_ptp_deg"] == pytest.approx(3.0) and m["heave_ptp_m"] == pytest.approx(0.03)
    assert m["actuator_force_ptp_n"] == {c: 3000.0 for c in ("l1", "r1", "l2", "r2")}
    assert m["tire_force_ptp_n"]["r2"] == 0.0 and m["stroke_ptp_m"]["r2"] == 9.0
    assert m["max_abs_current_a"] == 0.0


def test_unknown_controller_is_a_config_error():
    with pytest.raises(ConfigError, match="pid"):
        run_inproc(CFG, short("convex10", 0.1), "pid")


def cli(*args):
    return run_guarded([sys.executable, "-m", "vehicle_dcc.cli", *args])


@pytest.mark.parametrize("args, needle", [
    (["simulate", "--controller", "dcc", "--scenario", "nowhere"], "nowhere"),
    (["simulate", "--controller", "dcc", "--scenario", "convex10", "--params", "/no/such.yaml"], "/no/such.yaml"),
    (["simulate", "--controller", "dcc", "--scenario", "convex10", "--inject-fault", "kill:l1@2.0"], "--engine ros"),
    (["compare", "--scenario", "nowhere"], "nowhere"),
])
def test_bad_cli_input_gives_a_one_line_error(args, needle, capsys):
    """Exit status 2 and exactly one stderr line naming the bad value; no traceback. Through the command
    line's main in this process (its console script's entry; test_bad_input_properties runs real processes)."""
    from vehicle_dcc.cli import main

    code = main(args)
    err = capsys.readouterr().err
    assert code == 2
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and needle in lines[0], err


def test_simulate_writes_the_documented_json(tmp_path):
    scenario = tmp_path / "tiny.yaml"
    scenario.write_text("speed_km_h: 10.0\nduration_s: 0.4\nroad: {components: []}\n")
    out = tmp_path / "run.json"
    proc = cli("simulate", "--controller", "dcc", "--scenario", str(scenario), "--json", str(out))
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(out.read_text())
    assert set(doc) == {"controller", "scenario", "engine", "axles", "sim_time_s", "control_period_s", "steps",
                        "wall_time_s", "real_time_factor", "metrics"}
    assert doc["controller"] == "dcc" and doc["engine"] == "inproc" and doc["steps"] == 100
    for key in ("body_accel_ptp", "body_accel_rms", "pitch_ptp_deg", "roll_ptp_deg", "heave_ptp_m"):
        assert isinstance(doc["metrics"][key], float)
    assert set(doc["metrics"]["actuator_force_ptp_n"]) == {"l1", "r1", "l2", "r2", "l3", "r3"}


def object_interface_record(config, scenario, controller, spill_to=None, capacity=7):
    """The brief's step loop on the object interface (what the ROS plant node does), recorded by RunRecorder.add."""
    from vehicle_dcc.model.plant import Plant  # noqa: PLC0415
    from vehicle_dcc.sim.engine import build_controllers  # noqa: PLC0415

    plant = Plant(config, scenario, suspension="passive" if controller == "hps" else "active")
    central, corners = build_controllers(config, controller)
    recorder = RunRecorder(config.vehicle.geometry.ids, config.simulation.control_period_s, capacity=capacity,
                           spill_to=spill_to)
    latency = config.mpid.reference_latency_steps
    computed = []  # every step's references, by the step whose IMU they came from
    while not plant.finished:
        measurements = plant.corner_measurements()
        imu = plant.imu_sample()
        if corners is None:
            recorder.add(plant.log_row(), None)
            plant.advance(np.zeros(len(measurements)))
            continue
        if central is None:
            references = [None] * len(corners)
        else:
            # The CAN timing: step k applies what step k - L's IMU gave; before that the nominal stroke at rest.
            computed.append(central.update(imu))
            k = imu.step
            references = (computed[k - latency] if k >= latency
                          else [StrokeReferenceSample(k, 0.0, 0.0, 0.0)] * len(corners))
        commands = [c.update(m, r) for c, m, r in zip(corners, measurements, references)]
        recorder.add(plant.log_row(), commands)
        plant.advance(np.array([c.current_a for c in commands]))
    return recorder.finish()


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_fast_engine_path_records_bit_for_bit_what_the_object_interface_gives(controller, default):
    """run_inproc reads plant vectors and CornerController.update_values; the ROS graph uses
    corner_measurements()/update()/log_row(). Both must give the same record (and so the same metrics)."""
    scenario = short("convex10", 2.5)
    fast = run_inproc(default, scenario, controller).record
    slow = object_interface_record(default, scenario, controller)
    assert set(fast.signals) == set(slow.signals)
    for key in fast.signals:
        assert fast.signals[key].dtype == slow.signals[key].dtype, key
        np.testing.assert_array_equal(fast.signals[key], slow.signals[key], err_msg=key)
    assert np.any(slow.signals["current_a"] != 0.0) or controller == "hps"


@pytest.mark.parametrize("latency", [0, 2])
def test_the_reference_latency_is_the_same_in_both_step_loops_and_changes_the_ride(latency, default):
    """mpid.reference_latency_steps (default 1, the prototype's CAN cycle) moves when the corners apply
    the central references: the fast path and the brief's loop agree for any L, and L changes the run."""
    scenario = short("convex10", 2.5)
    config = dataclasses.replace(default, mpid=dataclasses.replace(default.mpid, reference_latency_steps=latency))
    fast = run_inproc(config, scenario, "mpid").record
    slow = object_interface_record(config, scenario, "mpid")
    for key in fast.signals:
        np.testing.assert_array_equal(fast.signals[key], slow.signals[key], err_msg=key)
    one_cycle = run_inproc(default, scenario, "mpid").record
    assert default.mpid.reference_latency_steps == 1
    assert not np.array_equal(fast.signals["current_a"], one_cycle.signals["current_a"])


def test_recorder_grows_and_rejects_a_row_with_other_keys():
    recorder = RunRecorder(("l1", "r1"), 0.004, capacity=1)
    for k in range(5):
        recorder.add({"time_s": k * 0.004, "stroke_m": np.array([k, -k], dtype=float)}, None)
    record = recorder.finish()
    assert len(recorder) == 5 and record.signals["stroke_m"][:, 1].tolist() == [0.0, -1.0, -2.0, -3.0, -4.0]
    assert record.signals["current_a"].shape == (5, 2) and not record.signals["saturated"].any()
    with pytest.raises(ConfigError, match="keys"):
        recorder.add({"time_s": 1.0}, None)


@pytest.mark.parametrize("controller", ["hps", "dcc"])
def test_a_recorder_that_spills_to_disk_gives_the_same_record(controller, default, tmp_path):
    """The ROS plant keeps its record on disk in blocks (flat memory on long runs): same record, bit for bit."""
    scenario = short("convex10", 2.5)  # 625 steps: 9 full blocks of 64 and a partial one
    fast = run_inproc(default, scenario, controller).record
    spilled = object_interface_record(default, scenario, controller, spill_to=tmp_path / "result", capacity=64)
    assert set(spilled.signals) == set(fast.signals)
    for key in fast.signals:
        assert spilled.signals[key].dtype == fast.signals[key].dtype, key
        np.testing.assert_array_equal(spilled.signals[key], fast.signals[key], err_msg=key)
    assert (tmp_path / "result.rows.f64").stat().st_size == fast.steps * 8 * json.loads(
        (tmp_path / "result.layout.json").read_text())["width"]


def test_a_killed_recording_process_leaves_its_flushed_blocks_readable(default, tmp_path):
    script = f"""
import os, signal, numpy as np
from vehicle_dcc.sim.engine import RunRecorder
r = RunRecorder(("l1", "r1"), 0.004, capacity=100, spill_to={str(tmp_path / "result")!r})
class C:
    current_a, saturated, fallback, faults = 0.5, True, False, 4
    force_error_n = stroke_reference_m = sliding_variable = disturbance_estimate = 0.0
for k in range(350):
    r.add({{"time_s": k * 0.004, "stroke_m": np.array([k, -k], dtype=float)}}, [C, C])
os.kill(os.getpid(), signal.SIGKILL)
"""
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert proc.returncode == -9, proc.stderr
    from vehicle_dcc.sim.engine import recover_record  # noqa: PLC0415

    record = recover_record(tmp_path / "result")
    assert record.steps == 300  # three whole blocks; the 50 rows still in memory died with the process
    assert record.signals["stroke_m"][:, 1].tolist() == [-float(k) for k in range(300)]
    assert record.signals["saturated"].all() and (record.signals["faults"] == 4).all()
    # a write cut short mid-row: the torn row is dropped, not misread
    with open(tmp_path / "result.rows.f64", "ab") as f:
        f.write(b"\x00" * 12)
    assert recover_record(tmp_path / "result").steps == 300


def test_recovering_a_record_that_is_not_there_names_the_path(tmp_path):
    with pytest.raises(ConfigError, match="nothing.layout.json"):
        from vehicle_dcc.sim.engine import recover_record  # noqa: PLC0415

        recover_record(tmp_path / "nothing")
    # a new recorder on the same prefix starts afresh instead of appending to an older run
    first = RunRecorder(("l1",), 0.004, capacity=2, spill_to=tmp_path / "r")
    for k in range(5):
        first.add({"time_s": float(k)}, None)
    first.finish()
    second = RunRecorder(("l1",), 0.004, capacity=2, spill_to=tmp_path / "r")
    second.add({"time_s": 9.0}, None)
    assert second.finish().signals["time_s"].tolist() == [9.0]
