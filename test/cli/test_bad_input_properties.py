"""Bad input everywhere a user can type or send something, as properties (hypothesis).

Every input is either accepted and then taken exactly as written (no silent change), or rejected
with a :class:`VehicleDccError` whose message names the offending key, value or spec; nothing
raises anything else. The message handlers (the corner and M-PID laws) answer any float64,
NaN, inf and 1e308 included, with a finite valve current inside the rated range, or finite
stroke references inside the stroke limits, and set the fallback/fault flags on bad input.
The number of generated cases per property is printed by the summary test at the end.
"""
from __future__ import annotations

import contextlib
import importlib
import io
import math
import os
import re
import subprocess
import sys
import tempfile
from collections import Counter
from dataclasses import fields
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from vehicle_dcc import cli
from vehicle_dcc.control import CornerController, MpidController
from vehicle_dcc.control.impedance import stroke_limits_m
from vehicle_dcc.control.registry import make_corner_law
from vehicle_dcc.errors import BagError, ConfigError, VehicleDccError
from vehicle_dcc.model.road import COMPONENT_TYPES
from vehicle_dcc.model.scenarios import SCENARIO_KEYS, scenario_from_mapping
from vehicle_dcc.params import ALL_SECTIONS, load_config, load_yaml
from vehicle_dcc.recording import BagReader, BagWriter, recover
from vehicle_dcc.reliability.faults import DELAY_TARGETS, PROCESS_TARGETS, parse_fault
from vehicle_dcc.signals import (FAULT_NONFINITE_INPUT, FAULT_REFERENCE_LOST, FAULT_REFERENCE_REJECTED,
                                 CornerMeasurement, ImuSample, StrokeReferenceSample)

CASES: Counter = Counter()
PROPERTY = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
CONFIG = load_config()
SCRATCH = Path(tempfile.mkdtemp(prefix="vehicle_dcc_props_"))

# --------------------------------------------------------------------------- value strategies

finite = st.floats(allow_nan=False, allow_infinity=False)
any_float = st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from([1e308, -1e308, 5e-324, 0.0, -0.0])
scalars = (any_float | st.integers(-10**12, 10**12) | st.booleans() | st.none()
           | st.text(max_size=8) | st.sampled_from([".nan", ".inf", "1e3", "true", "~"]))
# Keys of three or more characters: a message "names the key" only if the key itself is in it, as a
# whole word (one-letter keys were found in any message, whatever it named).
values = st.recursive(scalars, lambda inner: st.lists(inner, max_size=4) | st.dictionaries(
    st.text(min_size=3, max_size=6), inner, max_size=3), max_leaves=6)
identifier = st.text(alphabet="abcdefghijklmnopqrstuvwxyz_0123456789", min_size=3, max_size=12)


def names(message: str, key) -> bool:
    """``message`` holds ``key`` as written (or as Python shows it), not inside a longer word."""
    forms = {str(key), repr(str(key))[1:-1]}
    return any(re.search(rf"(?<![\w]){re.escape(f)}(?![\w])", message) for f in forms if len(f) >= 3)


def _assert_taken_as_written(config, text: str, where: str) -> None:
    """Every section.key a parameter file sets is in the loaded config as written (tuples for lists);
    a file that sets nothing loads the built-in config."""
    doc = load_yaml(text, where=where) or {}
    set_any = False
    for body in doc.values():
        for section, entries in (body["ros__parameters"] or {}).items():
            for key, value in entries.items():
                set_any = True
                got = getattr(getattr(config, section), key)
                expected = tuple(float(v) for v in value) if isinstance(value, list) else value
                assert got == expected, f"{section}.{key}: wrote {value!r}, loaded {got!r}"
    if not set_any:
        assert config == CONFIG


def _field_names(section: str) -> list[str]:
    return [f.name for f in fields(ALL_SECTIONS[section])]


@st.composite
def parameter_entry(draw):
    """(section, key, value): mostly real sections and keys with random values, sometimes made-up names."""
    section = draw(st.sampled_from(list(ALL_SECTIONS)) | identifier)
    if section in ALL_SECTIONS and draw(st.booleans()):
        key = draw(st.sampled_from(_field_names(section)))
    else:
        key = draw(identifier)
    default = getattr(getattr(CONFIG, section), key, None) if section in ALL_SECTIONS else None
    near = st.nothing()
    if isinstance(default, float):
        near = st.floats(min_value=-10 * abs(default) - 1, max_value=10 * abs(default) + 1)
    elif isinstance(default, tuple):
        near = st.lists(finite, min_size=0, max_size=7)
    return section, key, draw(values | near)


def _write_yaml(doc) -> Path:
    fd, name = tempfile.mkstemp(suffix=".yaml", dir=SCRATCH)
    with os.fdopen(fd, "w") as f:
        f.write(doc if isinstance(doc, str) else yaml.safe_dump(doc, sort_keys=False))
    return Path(name)


# --------------------------------------------------------------------------- parameter files

@PROPERTY
@given(entries=st.lists(parameter_entry(), min_size=1, max_size=3))
# found by a random search: keys that YAML would read as numbers must be named as written
@example(entries=[("vehicle", "0e0", 0.0)])
@example(entries=[("vehicle", "000", []), ("0e0", "000", 0.0)])
def test_parameter_file_with_random_keys_and_values_is_taken_exactly_or_rejected_by_name(entries):
    CASES["parameter files"] += 1
    doc: dict = {}
    for section, key, value in entries:
        doc.setdefault(section, {})[key] = value
    path = _write_yaml({"/**": {"ros__parameters": doc}})
    # What the file says, read with the project's (ROS-compatible, YAML 1.2 number) rules: '1E0' is 1.0.
    try:
        config = load_config(path)
    except ConfigError as err:
        message = str(err)
        named = [s for s in doc if s not in ALL_SECTIONS] + [k for s in doc.values() for k in s]
        assert any(names(message, n) for n in named), message
        return
    CASES["parameter files (accepted)"] += 1
    _assert_taken_as_written(config, path.read_text(), str(path))


@PROPERTY
@given(text=st.text(max_size=200) | st.builds(yaml.safe_dump, values))
def test_parameter_file_of_random_text_loads_or_is_one_config_error(text):
    CASES["parameter files (random text)"] += 1
    path = _write_yaml(text)
    try:
        config = load_config(path)
    except ConfigError as err:
        assert str(path) in str(err) or "/**" in str(err) or "ros__parameters" in str(err) or "section" in str(err), err
        return
    CASES["parameter files (random text, accepted)"] += 1
    _assert_taken_as_written(config, text, str(path))


# --------------------------------------------------------------------------- scenarios

@st.composite
def component(draw):
    kind = draw(st.sampled_from(list(COMPONENT_TYPES)) | scalars)
    known = [f for f in COMPONENT_TYPES[kind].__dataclass_fields__ if f != "kind"] \
        if isinstance(kind, str) and kind in COMPONENT_TYPES else []
    keys = draw(st.lists(st.sampled_from(known) if known else identifier, max_size=4) | st.lists(identifier, max_size=2))
    body = {k: draw(values | finite | st.sampled_from(["A", "C", "H", "independent", "same"])) for k in keys}
    if draw(st.booleans()):
        body["height_m"] = draw(finite)
    return {"type": kind, **body}


@st.composite
def scenario_document(draw):
    keys = draw(st.lists(st.sampled_from(SCENARIO_KEYS) | identifier, max_size=6, unique=True))
    doc = {}
    for key in keys:
        if key == "road":
            doc[key] = draw(st.fixed_dictionaries({"components": st.lists(component(), max_size=3)},
                                                  optional={"resolution_m": any_float}) | values)
        elif key in ("speed_km_h", "speed_m_s", "duration_s"):
            doc[key] = draw(any_float | st.floats(min_value=0.0, max_value=60.0) | values)
        else:
            doc[key] = draw(values)
    return doc


def _all_keys(node) -> set[str]:
    out: set[str] = set()
    if isinstance(node, dict):
        for k, v in node.items():
            out.add(str(k))
            out |= _all_keys(v)
    elif isinstance(node, list):
        for v in node:
            out |= _all_keys(v)
    return out


@PROPERTY
@given(doc=scenario_document() | values)
def test_scenario_document_is_taken_exactly_or_rejected_by_name(doc):
    CASES["scenario documents"] += 1
    try:
        scenario = scenario_from_mapping(doc, default_name="random", where="scenario file random.yaml")
    except VehicleDccError as err:
        message = str(err)
        assert "random" in message, message  # the file (or the scenario's name) is named, and the key (a
        # required one when it is missing):
        required = {"duration_s", "speed_km_h", "speed_m_s"}
        assert not isinstance(doc, dict) or any(names(message, k) for k in _all_keys(doc) | required), message
        return
    speed = doc["speed_m_s"] if "speed_m_s" in doc else doc["speed_km_h"] / 3.6
    assert scenario.speed_m_s == speed and scenario.duration_s == doc["duration_s"]
    assert len(scenario.road.components) == len(doc.get("road", {}).get("components", []))


# --------------------------------------------------------------------------- fault specs

@st.composite
def fault_spec_text(draw):
    if draw(st.booleans()):
        return draw(st.text(max_size=30))
    kind = draw(st.sampled_from(["kill", "nan", "inf", "stale", "drop", "delay"]) | identifier)
    target = draw(st.sampled_from(["l1", "r3", "l4", "x9", *PROCESS_TARGETS, *DELAY_TARGETS]) | identifier)
    time = draw(st.sampled_from(["2.0", "0", "-1", "nan", "inf", "1e400", "abc", ""]) | finite.map(repr))
    extra = draw(st.none() | st.sampled_from(["1.0", "-2", "nan", "x"]) | finite.map(repr))
    return f"{kind}:{target}@{time}" + (f"+{extra}" if extra is not None else "")


@PROPERTY
@given(spec=fault_spec_text())
def test_fault_spec_parses_to_what_it_says_or_is_rejected_naming_it(spec):
    CASES["fault specs"] += 1
    try:
        parsed = parse_fault(spec, 3)
    except ConfigError as err:
        assert repr(spec) in str(err) or repr(spec.strip()) in str(err), str(err)
        return
    # Accepted: every part is what the text says. KIND:TARGET@TIME[+EXTRA], TIME up to the first "+".
    head, _, tail = spec.strip().partition("@")
    kind, _, target = head.partition(":")
    time_text, plus, extra_text = tail.partition("+")
    extra = float(extra_text) if plus else None
    assert (parsed.kind, parsed.target, parsed.time_s) == (kind, target, float(time_text)), (spec, parsed)
    assert math.isfinite(parsed.time_s) and parsed.time_s >= 0.0
    assert parsed.restart_after_s == (extra if kind == "kill" else None), (spec, parsed)
    assert parsed.delay_s == (extra if kind == "delay" else None), (spec, parsed)
    assert extra is None or kind in ("kill", "delay"), (spec, parsed)
    # and its text (what launch hands to the plant) parses back to the same fault, float for float.
    again = parse_fault(str(parsed), 3)
    assert (again.kind, again.target, again.time_s, again.restart_after_s, again.delay_s) == \
        (parsed.kind, parsed.target, parsed.time_s, parsed.restart_after_s, parsed.delay_s), (spec, str(parsed))


# --------------------------------------------------------------------------- CLI flags

def _subcommands() -> dict[str, list]:
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    return {name: [a for a in p._actions if a.option_strings and a.dest != "help"] for name, p in sub.choices.items()}


SUBCOMMANDS = _subcommands()
GARBAGE = ["nan", "inf", "-1", "0", "", "x", "1e999", "no/such/file.yaml", "kill:z9@1", "/dev/null", "--", "-x"]


class _WouldRun(Exception):
    """Raised instead of starting a command's real work: the arguments were accepted."""


# Where each subcommand's real work starts once its checks have passed (module, attribute, looked up
# when the command runs). The in-process cases replace each with a stub raising _WouldRun, so an
# accepted argument list stops right there, at the same point on every run. Not a time limit: an
# earlier version stopped accepted commands with a 1 s SIGALRM whose handler raised, and an exception
# raised at whatever bytecode runs when the signal lands broke numba's first compile of the plant
# kernels inside servo-response (llvmlite objects freed twice, then a segmentation fault, or
# "RuntimeError: no compiled object yet" for the rest of the session; docs/journal/2026-12-reliability.md,
# tools/diagnostics/repro_alarm_numba.py). Every subcommand is listed, the ones that finish on their own with an
# empty list, so a new one has to say where its work starts (test_every_subcommand_says_where_its_work_starts).
WORK_ENTRIES: dict[str, list[tuple[str, str]]] = {
    "simulate": [("vehicle_dcc.sim.engine", "run_inproc"), ("vehicle_dcc.ros.orchestrate", "run_ros")],
    "compare": [("vehicle_dcc.sim.engine", "run_inproc"), ("vehicle_dcc.ros.orchestrate", "run_ros")],
    "faults": [("vehicle_dcc.reliability.campaign", "run_campaign")],
    "bus-impairment": [("vehicle_dcc.ros.orchestrate", "run_ros")],
    "design-impedance": [("vehicle_dcc.study.runner", "open_executor")],  # starts the study engine's cluster
    "servo-response": [("vehicle_dcc.sim.servo_bench", "full_report")],  # builds plants: numba's first compile
    "design-corner": [("vehicle_dcc.sim.corner_design", "search")],      # runs the design roads
    "margins": [("vehicle_dcc.sim.margins", "margins_report")],          # identifies laws, runs the truck
    "spread": [("vehicle_dcc.study.runner", "open_executor")],            # starts the study engine's cluster
    "study": [("vehicle_dcc.study.runner", "open_executor")],            # starts the Dask cluster
    "bus-traffic": [("vehicle_dcc.commands.bus_traffic", "measure_run")],  # starts a worker and its nodes
    # Finish on their own within a second: a road of at most a few 10^5 points, the modes of one vehicle,
    # and bag commands on paths that hold no bag (random words name nothing in the empty scratch folder).
    "road": [], "modes": [], "report": [], "bag": [], "replay": [],
}


# Random words never start with "/": an accepted command may write its output where a word points,
# and it must land in the scratch folder the CLI cases run in, not anywhere on the machine.
words = st.text(max_size=6).filter(lambda t: not t.startswith("/"))


@st.composite
def cli_argv(draw):
    command = draw(st.sampled_from(sorted(SUBCOMMANDS)))
    argv = [command]
    for action in draw(st.lists(st.sampled_from(SUBCOMMANDS[command]), max_size=4)) if SUBCOMMANDS[command] else []:
        argv.append(draw(st.sampled_from(action.option_strings)))
        if action.nargs != 0:
            choices = list(action.choices) if action.choices else []
            argv.append(draw(st.sampled_from(GARBAGE + choices) | words))
    if draw(st.booleans()):
        argv.append(draw(st.sampled_from(GARBAGE) | words))
    return argv


def _run_cli_in_process(argv: list[str]) -> tuple[int | str, str]:
    def would_run(*args, **kwargs):
        raise _WouldRun()

    targets = {(module, name) for entries in WORK_ENTRIES.values() for module, name in entries}
    saved = {(module, name): getattr(importlib.import_module(module), name) for module, name in targets}
    for module, name in targets:
        setattr(importlib.import_module(module), name, would_run)
    err, out = io.StringIO(), io.StringIO()
    cwd = os.getcwd()
    os.chdir(tempfile.mkdtemp(dir=SCRATCH, prefix="cli_"))  # relative output paths land here
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
            try:
                code: int | str = cli.main(argv)
            except SystemExit as exit_:
                code = exit_.code if isinstance(exit_.code, int) else 2
            except _WouldRun:
                code = "accepted"
    finally:
        os.chdir(cwd)
        for (module, name), original in saved.items():
            setattr(importlib.import_module(module), name, original)
    return code, err.getvalue()


def test_every_subcommand_says_where_its_work_starts():
    assert sorted(WORK_ENTRIES) == sorted(SUBCOMMANDS)
    for command, entries in WORK_ENTRIES.items():
        for module, name in entries:
            assert callable(getattr(importlib.import_module(module), name)), (command, module, name)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(argv=cli_argv())
def test_cli_flags_are_accepted_or_rejected_in_one_line_naming_the_value(argv):
    CASES["CLI argument lists (in process)"] += 1
    if any(a in ("-h", "--help", "--version") for a in argv):
        return
    if argv[0] in ("replay", "bus-traffic") and "--" in argv:
        return  # everything after -- is a positional path: covered by the named-path cases
    code, stderr = _run_cli_in_process(argv)
    assert "Traceback" not in stderr, stderr
    if code in (0, "accepted"):
        return
    assert code == 2, (code, stderr)
    # The error is one line (a value holding a line break is echoed with it, hence from "error:" on).
    assert stderr.count(" error: ") == 1, stderr
    last = stderr[stderr.rindex("vehicle-dcc", 0, stderr.index(" error: ") + 1):].strip()
    named = any((t and t in last) or repr(t) in last for t in argv[1:])  # as typed, or as Python shows it
    # argparse lists what it did not recognize verbatim, an empty string as nothing at all
    listed = "unrecognized arguments:" in last
    # a type=Path argument turns '' into '.', and the message names '.' (reported: '' reads the cwd)
    listed = listed or ("" in argv[1:] and (" . " in last or " .:" in last))
    assert named or listed or "required" in last or "expected" in last, (argv, last)


@pytest.mark.parametrize("argv", [
    ["simulate", "--controller", "dcc", "--scenario", "no_such_road"],
    ["simulate", "--controller", "dcc", "--scenario", "convex10", "--params", "/no/such.yaml"],
    ["simulate", "--controller", "dcc", "--scenario", "convex10", "--inject-fault", "kill:l9@1"],
    ["faults", "--duration", "nan"],
    ["faults", "--cases", "kill_everything"],
    ["report", "/no/such/bag"],
    ["bag", "info", "/dev/null"],
    ["compare", "--scenario", "convex10", "--controllers", "dcc", "warp"],
])
def test_real_cli_process_prints_one_error_line_and_exits_2(argv):
    CASES["CLI argument lists (real process)"] += 1
    proc = subprocess.run([sys.executable, "-m", "vehicle_dcc.cli", *argv], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr
    error_lines = [line for line in proc.stderr.splitlines() if "error" in line]
    assert len(error_lines) == 1, proc.stderr
    assert any(token in error_lines[0] for token in argv[1:] if len(token) > 2), error_lines[0]


# --------------------------------------------------------------------------- bag files

def _good_bag() -> bytes:
    from rclpy.serialization import serialize_message  # noqa: PLC0415
    from std_msgs.msg import String  # noqa: PLC0415

    path = SCRATCH / "good.mcap"
    if not path.exists():
        with BagWriter(path, chunk_size_bytes=1024) as writer:
            writer.add_topic("/chatter", "std_msgs/msg/String")
            for i in range(200):
                writer.write("/chatter", serialize_message(String(data=f"message {i}")), 1_000_000 * i)
    return path.read_bytes()


GOOD_BAG = _good_bag()


@st.composite
def damaged_bag(draw):
    data = bytearray(GOOD_BAG)
    how = draw(st.sampled_from(["truncate", "flip", "random", "splice"]))
    if how == "truncate":
        return bytes(data[:draw(st.integers(0, len(data) - 1))])
    if how == "flip":
        for _ in range(draw(st.integers(1, 8))):
            i = draw(st.integers(0, len(data) - 1))
            data[i] ^= draw(st.integers(1, 255))
        return bytes(data)
    if how == "splice":
        i = draw(st.integers(0, len(data)))
        return bytes(data[:i]) + draw(st.binary(max_size=64)) + bytes(data[i:])
    return draw(st.binary(max_size=512).map(lambda b: (b"\x89MCAP0\r\n" + b) if b[:1] == b"\x00" else b))


@PROPERTY
@given(data=damaged_bag())
def test_damaged_bag_reads_or_raises_bag_error_and_recovers_what_it_can(data):
    CASES["bag files"] += 1
    fd, name = tempfile.mkstemp(suffix=".mcap", dir=SCRATCH)
    with os.fdopen(fd, "wb") as f:
        f.write(data)
    path = Path(name)
    try:
        read = sum(1 for _ in BagReader(path).messages())
        assert read <= 200
    except BagError as err:
        assert path.name in str(err), str(err)
    try:
        reports = recover(path, output=path.with_suffix(".recovered.mcap"))
    except BagError as err:
        assert path.name in str(err) or "recovered" in str(err), str(err)
        return
    for report in reports:
        assert report.messages == sum(1 for _ in BagReader(report.file).messages()) <= 200


# --------------------------------------------------------------------------- message handlers

RATED_A = CONFIG.actuator.rated_current_a
STROKE_LOW, STROKE_HIGH = stroke_limits_m(CONFIG)


# Up to 1e300 (and NaN/inf): the laws themselves must cope. Beyond (~8e307) a law may overflow to NaN;
# the output guard every law runs behind (control.safety.SafeCornerLaw, in the engines and the node) then
# keeps the valve at null (second property).
sensor_float = st.floats(min_value=-1e300, max_value=1e300) | st.sampled_from([math.nan, math.inf, -math.inf, 0.0])


@st.composite
def measurement_sequence(draw, numbers=sensor_float):
    any_float = numbers
    n = draw(st.integers(1, 12))
    step = 0
    out = []
    for _ in range(n):
        step += draw(st.sampled_from([1, 1, 1, 0, -1, 5]))
        sample = CornerMeasurement(step, *(draw(any_float | st.floats(0.0, 3e7)) for _ in range(2)),
                                   *(draw(any_float | st.floats(-0.2, 0.1)) for _ in range(2)))
        reference = draw(st.none() | st.builds(StrokeReferenceSample, st.just(step), any_float, any_float, any_float))
        out.append((sample, reference))
    return out


@PROPERTY
@given(mode=st.sampled_from(["dcc", "servo"]), sequence=measurement_sequence())
def test_corner_law_answers_any_float64_with_a_finite_rated_current_and_flags(mode, sequence):
    CASES["corner handler sequences"] += 1
    law = CornerController("l1", CONFIG, mode)
    for m, reference in sequence:
        command = law.update(m, reference)
        assert math.isfinite(command.current_a) and abs(command.current_a) <= RATED_A, command
        if not all(map(math.isfinite, (m.cap_pressure_pa, m.rod_pressure_pa, m.stroke_m, m.stroke_rate_m_s))):
            assert command.fallback and command.current_a == 0.0 and command.faults & FAULT_NONFINITE_INPUT
        if mode == "servo" and reference is None:
            assert command.fallback and command.faults & FAULT_REFERENCE_LOST
        if mode == "servo" and reference is not None and not all(map(math.isfinite, (
                reference.stroke_m, reference.stroke_rate_m_s, reference.stroke_acceleration_m_s2))):
            assert command.fallback and command.faults & FAULT_REFERENCE_REJECTED


@PROPERTY
@given(mode=st.sampled_from(["dcc", "servo"]), sequence=measurement_sequence(any_float))
def test_corner_node_guard_keeps_the_valve_finite_for_every_float64_including_near_max(mode, sequence):
    CASES["corner handler sequences (full float64, guarded)"] += 1
    law = make_corner_law(mode, "l1", CONFIG)
    for m, reference in sequence:
        command = law.update(m, reference)
        assert math.isfinite(command.current_a) and abs(command.current_a) <= RATED_A, command
        if not math.isfinite(law.law.current_a):
            CASES["law overflowed to a non-finite current (guarded)"] += 1
            assert command.fallback and command.faults & FAULT_NONFINITE_INPUT


@PROPERTY
@given(samples=st.lists(st.tuples(st.lists(any_float, min_size=10, max_size=10), st.sampled_from([1, 1, 0, -1])),
                        min_size=1, max_size=10))
def test_mpid_law_answers_any_imu_sample_with_finite_references_inside_the_stroke_limits(samples):
    CASES["M-PID handler sequences"] += 1
    law = MpidController(CONFIG)
    step = 0
    for numbers, advance in samples:
        step += advance
        imu = ImuSample(step, tuple(numbers[:4]), tuple(numbers[4:7]), tuple(numbers[7:10]))
        references = law.update(imu)
        assert len(references) == 2 * CONFIG.axles
        for r in references:
            assert all(map(math.isfinite, (r.stroke_m, r.stroke_rate_m_s, r.stroke_acceleration_m_s2))), r
            assert STROKE_LOW - 1e-12 <= r.stroke_m <= STROKE_HIGH + 1e-12, r
        if not all(map(math.isfinite, numbers[:4])):
            assert law.faults & FAULT_NONFINITE_INPUT


# --------------------------------------------------------------------------- summary

def test_zz_summary_of_generated_cases(capsys):
    """Runs last in this module: prints how many cases each property ran (the figure for the report)."""
    total = sum(CASES.values())
    lines = [f"bad-input cases: {total} in all"] + [f"  {name}: {count}" for name, count in sorted(CASES.items())]
    with capsys.disabled():
        print("\n" + "\n".join(lines))
    if len(CASES) >= 10:  # the whole module ran (not a -k selection): every property produced cases
        assert all(count > 0 for name, count in CASES.items() if "overflowed" not in name), CASES
        assert total >= 1000, CASES
