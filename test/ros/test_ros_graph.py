"""The distributed node graph for real: every node its own process over DDS, lockstep results
bit-identical to the in-process engine, the graph as read from ROS, and faults survived."""
import json
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from graph_checks import assert_moves, assert_same_record, assert_same_telemetry, rough_road
from proc_guard import run_guarded
from proc_wait import wait_for_file

from vehicle_dcc import topics
from vehicle_dcc.errors import ConfigError
from vehicle_dcc.model.scenarios import load_scenario
from vehicle_dcc.params import load_config
from vehicle_dcc.reliability.faults import fault_step
from vehicle_dcc.ros.launch import ORCHESTRATOR_NODE
from vehicle_dcc.ros.orchestrate import run_ros
from vehicle_dcc.sim.engine import COMMAND_FIELDS, run_inproc


@pytest.fixture(scope="module")
def config():
    return load_config()


def short(name: str, duration_s: float):
    return replace(load_scenario(name), duration_s=duration_s)


LOCKSTEP_S = 1.0  # 250 steps of rough_road: every wheel moves from step 0


def _impaired_bus():
    from vehicle_dcc.bus.impairment import BusImpairment

    return BusImpairment(delay_cycles=3, jitter_cycles=1, loss_prob=0.2, seed=4)


@pytest.fixture(scope="module")
def lockstep(config, tmp_path_factory):
    """One fault-free lockstep graph run per controller on the rough road, each with its in-process run;
    shared by the comparison, the graph-shape and the bus tests, so each graph runs once. The DCC graph runs
    on an impaired bus: its corners receive nothing from the bus, so the impairment cannot touch it, and
    its run must be the engine's all the same (test_bus_impairment_... says so in its own terms)."""
    scenario = rough_road(LOCKSTEP_S)
    runs = {}
    for controller in ("hps", "dcc", "mpid"):
        ros = run_ros(config, scenario, controller, run_dir=tmp_path_factory.mktemp(f"lockstep_{controller}"),
                      impairment=_impaired_bus() if controller == "dcc" else None)
        runs[controller] = (ros, run_inproc(config, scenario, controller))
    return runs


@pytest.mark.parametrize("controller", ["hps", "dcc", "mpid"])
def test_lockstep_graph_gives_bit_identical_records_and_metrics_to_inproc(lockstep, controller):
    ros, inproc = lockstep[controller]
    assert ros.steps == inproc.steps == 250
    assert_moves(inproc.record, controller)
    assert_same_record(ros.record, inproc.record, controller=controller)  # every signal, bit for bit
    assert json.dumps(ros.metrics, sort_keys=True) == json.dumps(inproc.metrics, sort_keys=True)
    assert ros.extra["faults"] == []
    assert ros.extra["completed"] is True


def test_the_1_ms_corner_overlay_runs_on_the_graph_bit_identical_to_inproc(tmp_path):
    """config/dcc_corner_1ms.yaml (the corner designed for a 1 ms loop) on the ROS graph: the corners, the
    plant and the logger take the period and the gains from the parameters they are given, and the lockstep
    run is the in-process one, bit for bit (0.25 s: 250 steps at 1 ms, every wheel moving)."""
    from vehicle_dcc.params import builtin_overlay

    fast = load_config(builtin_overlay("dcc_corner_1ms"))
    scenario = rough_road(0.25)
    ros = run_ros(fast, scenario, "dcc", run_dir=tmp_path)
    inproc = run_inproc(fast, scenario, "dcc")
    assert ros.steps == inproc.steps == 250 and ros.record.control_period_s == 0.001
    assert_moves(inproc.record, "dcc")
    assert_same_record(ros.record, inproc.record, controller="dcc")
    assert json.dumps(ros.metrics, sort_keys=True) == json.dumps(inproc.metrics, sort_keys=True)
    # not the 4 ms gains at 1 ms: the designed corner commands other currents on the same road
    shipped = run_inproc(load_config().at_control_period(0.001), scenario, "dcc")
    assert not np.array_equal(shipped.record.signals["current_a"], inproc.record.signals["current_a"])


def _assert_own_topics_only(graph: dict, corners, mode: str, namespace: str = topics.ROOT_NAMESPACE) -> None:
    """Every corner subscribes to its own sensors (and in servo mode its own reference) and nothing else,
    /clock included; the orchestrator follows the plant's low-rate progress, no per-step topic. The graph
    holds fully qualified names: the topics of topics.py resolved in the run's namespace."""
    def full(*names):
        return {topics.resolve(n, namespace) for n in names}

    for corner in corners:
        node = graph[topics.node_name_corner(corner)]
        own = full(topics.corner_pressure(corner), topics.corner_stroke(corner))
        if mode == "servo":
            own |= full(topics.corner_stroke_reference(corner))
        assert set(node["subscriptions"]) == own, corner
        assert set(node["publications"]) == full(topics.corner_valve_current(corner), topics.corner_telemetry(corner))
    assert graph[ORCHESTRATOR_NODE]["subscriptions"] == sorted(full(topics.PLANT_PROGRESS))
    assert full(topics.PLANT_PROGRESS) <= set(graph[topics.PLANT_NODE]["publications"])


def test_graph_shows_each_corner_subscribing_only_to_its_own_topics(config, lockstep):
    graph = lockstep["dcc"][0].extra["graph"]
    corners = config.vehicle.geometry.ids
    assert set(graph) == {topics.PLANT_NODE, ORCHESTRATOR_NODE} | {topics.node_name_corner(c) for c in corners}
    _assert_own_topics_only(graph, corners, "dcc")
    assert set(graph[topics.PLANT_NODE]["subscriptions"]) == {topics.resolve(topics.corner_valve_current(c))
                                                              for c in corners}


def test_mpid_graph_has_the_central_node_and_servo_corners_on_their_own_topics(config, lockstep):
    graph = lockstep["mpid"][0].extra["graph"]
    corners = config.vehicle.geometry.ids
    assert graph[topics.MPID_NODE]["subscriptions"] == [topics.resolve(topics.IMU)]  # time from the IMU stamps
    assert set(graph[topics.MPID_NODE]["publications"]) == {topics.resolve(topics.corner_stroke_reference(c))
                                                            for c in corners}
    _assert_own_topics_only(graph, corners, "servo")


def _killed(result, where: str) -> dict:
    return next(f for f in result.extra["faults"] if f["kind"] == "killed" and f["where"] == where)


def _died_without_shutdown(run_dir: Path, corner: str) -> bool:
    """The corner's process ended without its orderly close: a SIGTERMed corner prints its totals last
    (corner_controller.close); a SIGKILLed one never does."""
    log = (run_dir / "logs" / f"{topics.node_name_corner(corner)}.log").read_text(errors="replace")
    return "corner totals:" not in log


def _last_answered_step(run_dir: Path, corner: str) -> int:
    """The newest step the corner answered, from its stats file (written every second and on exit; -1 if
    it never wrote one)."""
    stats = run_dir / f"corner_stats_{corner}.json"
    return json.loads(stats.read_text())["last_step"] if stats.exists() else -1


def test_killing_one_corner_mid_run_leaves_it_on_fallback_and_the_others_unaffected(config, tmp_path):
    scenario = rough_road(2.0)
    result = run_ros(config, scenario, "dcc", run_dir=tmp_path, faults=["kill:l1@1.0"], step_timeout_s=2.5)
    assert result.extra["completed"] is True and result.steps == 500
    # the plant held before step K until the kill was carried out: l1 answered K - 1 and never saw K
    kill_step = fault_step(1.0, config.simulation.control_period_s)
    assert kill_step == 250
    killed = _killed(result, "l1")
    assert (killed["step"], killed["held"], killed["time_s"]) == (kill_step, True, 1.0)
    assert [h["step"] for h in result.extra["lockstep"]["fault_holds"]] == [kill_step]
    lost = [f for f in result.extra["faults"] if f["where"] == "l1" and f["kind"] in ("corner_lost", "timeout")]
    assert [f["step"] for f in lost] == [kill_step]
    # l1's process is gone: it never reached its shutdown, and answered nothing from step K on; every other
    # corner lived to the end, answered the last step and was stopped in order
    corners = config.vehicle.geometry.ids
    others = [c for c in corners if c != "l1"]
    assert _died_without_shutdown(tmp_path, "l1")
    assert _last_answered_step(tmp_path, "l1") < kill_step
    for corner in others:
        assert not _died_without_shutdown(tmp_path, corner), corner
        assert _last_answered_step(tmp_path, corner) == result.steps - 1, corner
    # from step K the plant holds l1's valve at null with the fallback flag, every step to the end
    l1 = corners.index("l1")
    signals = result.record.signals
    assert np.all(signals["current_a"][kill_step:, l1] == 0.0)
    assert np.all(signals["fallback"][kill_step:, l1])
    # up to the kill the run is the fault-free run, every signal bit for bit, and the truck moves
    inproc = run_inproc(config, scenario, "dcc").record
    assert_moves(inproc, "dcc", steps=slice(0, kill_step))
    assert_same_record(result.record, inproc, steps=slice(0, kill_step), controller="dcc")
    # Step K itself: the state came from currents of K - 1, so every plant signal is still the fault-free
    # one, and so is each other corner's answer to it; only l1's command differs. From K + 1 l1's null
    # valve moves the body under every corner, so no in-process run without the fault matches them.
    at_kill = slice(kill_step, kill_step + 1)
    commands = [key for key, _, _ in COMMAND_FIELDS]
    assert_same_record(result.record, inproc, steps=at_kill, keys=[k for k in signals if k not in commands])
    assert_same_record(result.record, inproc, steps=at_kill, keys=commands,
                       columns=[corners.index(c) for c in others], controller="dcc")
    # the others went on with their own law through the end: never on fallback, never a fault, still moving
    other_cols = [corners.index(c) for c in others]
    assert not np.any(signals["fallback"][:, other_cols])
    assert not np.any(signals["faults"][:, other_cols])
    assert_moves(result.record, "dcc", steps=slice(kill_step, None), corners=others)
    # a fault run's plant listens for the orchestrator's word; the corners' graph is unchanged
    assert topics.resolve(topics.FAULTS_CARRIED_OUT) in result.extra["graph"][topics.PLANT_NODE]["subscriptions"]
    assert topics.resolve(topics.FAULTS_CARRIED_OUT) in result.extra["graph"][ORCHESTRATOR_NODE]["publications"]


def test_killing_the_central_node_is_reported_as_loss_of_the_centralized_scheme(config, tmp_path):
    # the plant waits longer than the corners wait for their references, so the corners answer first
    scenario = rough_road(1.6)
    result = run_ros(config, scenario, "mpid", run_dir=tmp_path, faults=["kill:mpid@0.8"], step_timeout_s=4.0)
    assert result.extra["completed"] is True
    kill_step = fault_step(0.8, config.simulation.control_period_s)
    assert kill_step == 200
    killed = _killed(result, "mpid")
    # landed on its step, after the node had sent the references of step K - 1 (its detail says if not)
    assert (killed["step"], killed["held"]) == (kill_step, True)
    assert killed["detail"] == f"kill:mpid@0.8: SIGKILL {topics.MPID_NODE}"
    # The corners apply the references of step k - L at step k (the CAN timing): the last ones the killed
    # node sent (step K - 1) reach step K - 1 + L; from the step after, every corner lost its references
    # and held its valve at null, reporting the fault.
    lost_from = kill_step - 1 + config.mpid.reference_latency_steps + 1
    lost = (result.record.signals["faults"] & 4) != 0  # FAULT_REFERENCE_LOST
    assert not np.any(lost[:lost_from])
    assert np.all(lost[lost_from:])
    assert np.all(result.record.signals["current_a"][lost_from:] == 0.0)
    # up to there the run is the fault-free run, every signal bit for bit, and the truck moves
    inproc = run_inproc(config, scenario, "mpid").record
    assert_moves(inproc, "mpid", steps=slice(0, lost_from))
    assert_same_record(result.record, inproc, steps=slice(0, lost_from), controller="mpid")
    # the orchestrator watched the last corner's references for that (a fault run's graph only)
    watched = topics.resolve(topics.corner_stroke_reference(config.vehicle.geometry.ids[-1]))
    assert result.extra["graph"][ORCHESTRATOR_NODE]["subscriptions"] == sorted([topics.resolve(topics.PLANT_PROGRESS),
                                                                                 watched])


def test_a_kill_in_real_time_lands_when_the_orchestrator_sees_its_step_and_says_which(config, tmp_path):
    period_s = config.simulation.control_period_s
    # step_timeout_s: in real time, l1 is lost once it left that much simulated time of steps unanswered, counted
    # in steps whose samples went out (a loaded machine skips many: 185 of 250 in one run, so 0.25 s was too long)
    result = run_ros(config, rough_road(2.0), "dcc", run_dir=tmp_path, faults=["kill:l1@0.4"], timing="realtime",
                     step_timeout_s=0.1)
    assert result.extra["completed"] is True
    killed = _killed(result, "l1")
    # nothing holds in real time: the plant was at this step or later, and it steps on
    assert killed["held"] is False and killed["step"] >= fault_step(0.4, period_s)
    assert killed["step"] == round(killed["time_s"] / period_s)
    assert topics.resolve(topics.FAULTS_CARRIED_OUT) not in result.extra["graph"][topics.PLANT_NODE]["subscriptions"]
    # l1's process is gone (it never reached its shutdown); every other corner lived to the end
    corners = config.vehicle.geometry.ids
    others = [c for c in corners if c != "l1"]
    assert _died_without_shutdown(tmp_path, "l1")
    assert not any(_died_without_shutdown(tmp_path, c) for c in others)
    signals = result.record.signals
    # the plant lost l1 at a step after the kill and held its valve at null from then to the end (before,
    # it applied l1's last current for the rest of the run, without fallback)
    rt = result.extra["realtime"]
    assert rt["lost_after_steps"] == 25  # 0.1 s of 4 ms steps
    lost = [f for f in result.extra["faults"] if f["kind"] in ("timeout", "corner_lost", "recovered")]
    l1 = corners.index("l1")
    # The rule counts only steps whose samples went out: a loaded machine skips steps (their period was over
    # before they began; one 1 s run under xdist beside another graph skipped 144 of 250, and the plant never
    # reached 25 sent steps after the kill). With fewer than lost_after_steps sent after the kill the rule
    # need not have fired; the 2 s run makes that branch one of ~95 % of the steps after the kill skipped.
    sent_after_kill = set(range(killed["step"], result.steps)) - set(rt["skipped_at_steps"])
    kinds = [(f["kind"], f["where"]) for f in lost]
    # the count restarts at l1's last answer to arrive, which may be one already on its way when it died
    # (an answer to K or K - 1 delivered during a later step): a few sent steps' allowance for those
    in_flight_steps = 5
    if len(sent_after_kill) >= rt["lost_after_steps"] + in_flight_steps:
        assert kinds == [("timeout", "l1")], (result.extra["faults"], killed, rt)
    else:
        assert kinds in ([], [("timeout", "l1")]), (result.extra["faults"], len(sent_after_kill))
        if not lost:
            assert not np.any(signals["fallback"][:, l1])
            return
    lost_step = lost[0]["step"]
    assert killed["step"] <= lost_step < result.steps
    assert not np.any(signals["fallback"][:lost_step, l1])
    assert np.all(signals["fallback"][lost_step:, l1]) and np.all(signals["current_a"][lost_step:, l1] == 0.0)
    # the other corners never fell back, and their valves kept moving after the kill
    other_cols = [corners.index(c) for c in others]
    assert not np.any(signals["fallback"][:, other_cols])
    assert_moves(result.record, "dcc", steps=slice(killed["step"], None), corners=others)


# One run for the sensor faults and the kill the run never reaches: each sensor fault on its own corner (they
# act per corner), the kill on a fourth, and the last two corners untouched.
SENSOR_FAULTS = {"l1": "nan", "r2": "inf", "l3": "stale"}
SENSOR_FAULT_S = 0.5


@pytest.fixture(scope="module")
def sensor_faults_run(config, tmp_path_factory):
    faults = [f"{kind}:{corner}@{SENSOR_FAULT_S}" for corner, kind in SENSOR_FAULTS.items()] + ["kill:r1@30"]
    return run_ros(config, short("convex10", 1.5), "dcc", run_dir=tmp_path_factory.mktemp("sensor_faults"),
                   faults=faults)


@pytest.mark.parametrize("corner, kind", list(SENSOR_FAULTS.items()))
def test_bad_sensor_values_never_reach_a_valve(config, sensor_faults_run, corner, kind):
    result = sensor_faults_run
    currents = result.record.signals["current_a"]
    assert np.all(np.isfinite(currents))
    i = config.vehicle.geometry.ids.index(corner)
    # a non-finite sample is refused at once, from the fault's own step K; a frozen one shows from the step
    # after it, the first whose stamp does not advance
    onset = fault_step(SENSOR_FAULT_S, config.simulation.control_period_s) + (kind == "stale")
    fallback = result.record.signals["fallback"][:, i]
    assert not np.any(fallback[:onset]) and np.all(fallback[onset:]), (kind, np.flatnonzero(fallback)[:3])
    assert np.all(currents[onset:, i] == 0.0)
    assert np.any(currents[:onset, i] != 0.0)  # its law ran before the fault


def test_a_kill_the_run_never_reached_is_reported_as_skipped(config, sensor_faults_run):
    result = sensor_faults_run
    assert result.extra["completed"] is True
    assert [(f["kind"], f["where"]) for f in result.extra["faults"]] == [("fault_skipped", "r1")]
    # the plant was told to hold before step 7500, which it never reached: it held nowhere
    assert result.extra["lockstep"]["fault_holds"] == []
    untouched = [config.vehicle.geometry.ids.index(c) for c in config.vehicle.geometry.ids if c not in SENSOR_FAULTS]
    assert not np.any(result.record.signals["fallback"][:, untouched])


def test_bad_fault_spec_is_rejected_before_anything_starts(config, tmp_path):
    with pytest.raises(ConfigError, match="kill:x9@1"):
        run_ros(config, short("convex10", 0.5), "dcc", run_dir=tmp_path, faults=["kill:x9@1"])
    assert not (tmp_path / "logs").exists()


def test_a_bad_observer_count_is_rejected_before_anything_starts(config, tmp_path):
    with pytest.raises(ConfigError, match=r"observers = -1: a whole number >= 0"):
        run_ros(config, short("convex10", 0.5), "dcc", run_dir=tmp_path, observers=-1)
    assert not (tmp_path / "logs").exists()


@pytest.mark.parametrize("params, named, reason", [
    (["hold_at_steps:=[0]"], "hold_at_steps = ", "expected a list of whole step numbers >= 1"),
    (["hold_at_steps:='[3, x]'"], "hold_at_steps = ", "expected a list of whole step numbers >= 1"),
    (["hold_at_steps:=[5]", 'corner_restarts:=["x9@5"]'], "corner_restarts = ", "'x9@5' is not CORNER@STEP"),
    (["hold_at_steps:=[5]", 'corner_kills:=["l1@6"]'], "corner_kills = ", "a step of hold_at_steps = [5]")])
def test_the_plant_rejects_bad_hold_steps_by_name(params, named, reason):
    """In this process (the node's constructor, which its main turns into one line and status 2, as the real
    process below shows): no interpreter and kernel start-up per case."""
    import rclpy

    from vehicle_dcc.ros.nodes.plant_sim import PlantSimNode

    rclpy.init(args=["plant_sim", "--ros-args", *[a for p in params for a in ("-p", p)]])
    try:
        with pytest.raises(ConfigError) as refused:
            PlantSimNode()
    finally:
        rclpy.try_shutdown()
    assert named in str(refused.value) and reason in str(refused.value), refused.value


def test_the_plant_refuses_to_hold_in_real_time():
    proc = run_guarded([sys.executable, "-m", "vehicle_dcc.ros.nodes.plant_sim", "--ros-args",
                        "-p", "hold_at_steps:=[5]", "-p", "timing:=realtime"])
    assert proc.returncode == 2, proc.stderr
    assert "hold_at_steps = [5]: only a lockstep plant can hold (timing = 'realtime')" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_node_runs_by_itself_and_rejects_a_bad_parameter_by_name():
    proc = run_guarded([sys.executable, "-m", "vehicle_dcc.ros.nodes.corner_controller", "--ros-args",
                        "-p", "corner:=z9"])
    assert proc.returncode == 2
    assert "corner = 'z9'" in proc.stderr
    assert "Traceback" not in proc.stderr


@pytest.fixture
def long_run(tmp_path):
    """Starts a separate orchestrator process whose 600 s DCC run has started its plant, and makes sure
    that, whatever the test finds, nothing of it outlives the test: every run of this session shares the
    session's domain, so a leftover plant would drive the next test's corners (it once did: three later
    tests failed with corners that never answered step 0).

    The orchestrator gets SIGINT as a terminal's Ctrl-C finds it, Python's KeyboardInterrupt: a suite
    started as a background job (``make test &`` in a script: a shell without job control starts it with
    SIGINT and SIGQUIT ignored, and exec keeps an ignored signal ignored) would hand the orchestrator an
    ignored SIGINT, and Python then installs no handler of its own. That was the cause of the failure
    above: the orchestrator's faulthandler stack showed its main loop still watching the plant 60 s after
    the SIGINT."""
    started: list[subprocess.Popen] = []

    def start() -> subprocess.Popen:
        script = ("import signal; signal.signal(signal.SIGINT, signal.default_int_handler);"
                  "from dataclasses import replace; from vehicle_dcc.params import load_config;"
                  "from vehicle_dcc.model.scenarios import load_scenario; from vehicle_dcc.ros.orchestrate import run_ros;"
                  f"run_ros(load_config(), replace(load_scenario('convex10'), duration_s=600.0), 'dcc', run_dir=r'{tmp_path}')")
        # Output to a file, not a pipe nobody reads (a full pipe would block the orchestrator); -X faulthandler
        # so that an orchestrator that does not stop can be asked where it hangs (SIGABRT, _stop_or_explain).
        log = open(tmp_path / "orchestrator.log", "wb")  # noqa: SIM115 - closed when the test ends
        proc = subprocess.Popen([sys.executable, "-X", "faulthandler", "-c", script], stdout=log,
                                stderr=subprocess.STDOUT)
        log.close()
        started.append(proc)
        # under way: the plant has stepped through its first record block (written as it goes, 1 s of steps),
        # waited for under the orchestrator's CPU-time guard, not for a fixed time
        wait_for_file(tmp_path / "result.rows.f64", proc)
        return proc

    yield start
    for proc in started:
        if proc.poll() is None:
            proc.kill()  # its nodes die with it (PR_SET_PDEATHSIG, ros/launch.py)
            proc.wait()
    subprocess.run(["pkill", "-KILL", "-f", str(tmp_path)], check=False)


def _stop_or_explain(proc: subprocess.Popen, log: Path, timeout_s: float = 60.0) -> None:
    """Wait for the orchestrator to exit; if it does not, fail with the Python stack of each of its threads."""
    try:
        proc.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGABRT)  # faulthandler prints every thread's stack, then the process ends
        proc.wait(timeout=30)
        pytest.fail(f"the orchestrator did not exit within {timeout_s:g} s; its output ends:\n"
                    f"{log.read_text(errors='replace')[-6000:]}")


def test_sigint_to_the_orchestrator_leaves_no_orphan_processes(tmp_path, long_run):
    proc = long_run()
    proc.send_signal(signal.SIGINT)
    _stop_or_explain(proc, tmp_path / "orchestrator.log")
    leftovers = subprocess.run(["pgrep", "-f", str(tmp_path)], capture_output=True, text=True).stdout.split()
    assert leftovers == []


def test_recorded_graph_run_reports_the_live_metrics_and_replays_the_controller(config, recorded_dcc, tmp_path):
    bag, run_dir, live, scenario = recorded_dcc  # the session's (test/ros/conftest.py)
    # with the logger in the loop the graph is still the in-process engine, every signal bit for bit
    inproc = run_inproc(config, scenario, "dcc").record
    assert_moves(inproc, "dcc")
    assert_same_record(live.record, inproc, controller="dcc")
    assert_same_telemetry(bag, inproc)  # and the corners' own telemetry, which only the bag holds
    stats = json.loads((run_dir / "logger_stats.json").read_text())
    assert all(s["received"] == s["written"] + s["repeats"] and s["failed"] == 0 for s in stats.values())
    assert live.extra["recording"]["complete"] is True, live.extra["recording"]["summary"]
    assert stats[topics.resolve(topics.PLANT_STATE)]["written"] == live.steps
    report_json = tmp_path / "report.json"
    cli = [sys.executable, "-m", "vehicle_dcc.cli"]
    report = run_guarded([*cli, "report", str(bag), "--json", str(report_json)])
    assert report.returncode == 0, report.stderr
    reported = json.loads(report_json.read_text())["metrics"]
    assert json.dumps(reported, sort_keys=True) == json.dumps(live.metrics, sort_keys=True)
    verify = run_guarded([*cli, "replay", str(bag), "--verify-controller", "r3"])
    assert verify.returncode == 0, verify.stdout + verify.stderr
    assert f"{live.steps} bit-identical, 0 mismatched" in verify.stdout


def test_bus_impairment_cannot_touch_dcc_and_changes_the_centralized_scheme(config, lockstep, tmp_path):
    """The ideal-bus runs, and the DCC run on the impaired bus, are the lockstep fixture's."""
    scenario = rough_road(LOCKSTEP_S)
    dcc, ideal_dcc = lockstep["dcc"][0], lockstep["dcc"][1].record
    assert_moves(ideal_dcc, "dcc")
    assert_same_record(dcc.record, ideal_dcc, controller="dcc")  # DCC corners receive nothing from the bus
    mpid = run_ros(config, scenario, "mpid", run_dir=tmp_path / "mpid_bad", impairment=_impaired_bus())
    ideal_mpid = lockstep["mpid"][1].record
    assert_moves(ideal_mpid, "mpid")
    # the references come late and some not at all: the valves answer otherwise, and so does the body
    for key in ("current_a", "body_accel_m_s2"):
        assert not np.array_equal(mpid.record.signals[key], ideal_mpid.signals[key]), key
    assert json.dumps(mpid.metrics, sort_keys=True) != json.dumps(lockstep["mpid"][0].metrics, sort_keys=True)
    assert np.all(np.isfinite(mpid.record.signals["current_a"]))


@pytest.mark.parametrize("how", [signal.SIGTERM, signal.SIGKILL])
def test_a_terminated_or_killed_orchestrator_leaves_no_node_running(tmp_path, long_run, how):
    proc = long_run()
    proc.send_signal(how)
    _stop_or_explain(proc, tmp_path / "orchestrator.log")
    deadline = time.monotonic() + 30  # SIGKILL: the kernel kills the nodes (PR_SET_PDEATHSIG)
    leftovers = ["?"]
    while time.monotonic() < deadline and leftovers:
        leftovers = subprocess.run(["pgrep", "-f", str(tmp_path)], capture_output=True, text=True).stdout.split()
        time.sleep(0.5)
    assert leftovers == []
