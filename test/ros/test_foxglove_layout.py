"""The shipped Foxglove layout (config/foxglove/vehicle_dcc.json) against a bag recorded on the real graph:
every topic and field path it plots exists in the bag's own schemas, per-corner labels name the corner
at that index, and /plant/state as recorded over DDS holds the live run's record bit for bit."""
from __future__ import annotations

import importlib.util
import json
import re
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys.base import Nodetype

from vehicle_dcc import topics
from vehicle_dcc.recording import BagReader, plant_state, record_from_bag

ROOT = Path(__file__).resolve().parents[2]
LAYOUT = ROOT / "config" / "foxglove" / "vehicle_dcc.json"
NUMERIC = {"float32", "float64", "int8", "int16", "int32", "int64", "uint8", "uint16", "uint32", "uint64", "bool"}
_STEP = re.compile(r"\.([A-Za-z_][A-Za-z0-9_]*)(?:\[(-?\d+)\])?")


def _generator():
    spec = importlib.util.spec_from_file_location("make_foxglove_layout", ROOT / "tools" / "make_foxglove_layout.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _leaves(tree) -> list[str]:
    return [tree] if isinstance(tree, str) else _leaves(tree["first"]) + _leaves(tree["second"])


def _plot_paths(layout: dict) -> list[tuple[str, str]]:
    return [(p["value"], p.get("label", "")) for pid, cfg in layout["configById"].items() if pid.startswith("Plot!")
            for p in cfg["paths"]]


@pytest.fixture(scope="module")
def graph_bag(recorded_dcc):
    """A short DCC run on the node graph, recorded by the imu_logger as `simulate --record` records it
    (the session's, test/ros/conftest.py)."""
    bag, _, live, _ = recorded_dcc
    assert live.extra["recording"]["complete"] is True, live.extra["recording"]["summary"]
    return bag, live


def test_the_shipped_layout_is_the_generators_output_and_every_panel_is_placed():
    layout = json.loads(LAYOUT.read_text())
    assert LAYOUT.read_text() == _generator().render(3)  # regenerate: python tools/make_foxglove_layout.py
    assert sorted(_leaves(layout["layout"])) == sorted(layout["configById"])
    titles = " | ".join(cfg.get("title", "") for cfg in layout["configById"].values())
    for wanted in ("acceleration", "Pitch", "roll", "stroke", "force", "current"):
        assert wanted in titles


def test_a_layout_for_a_namespaced_run_plots_that_namespace_only():
    paths = [path for path, _ in _plot_paths(_generator().layout(3, "/truck2"))]
    assert paths and all(path.startswith(("/truck2/plant/state.", "/truck2/imu/data.")) for path in paths)
    with pytest.raises(SystemExit):  # a relative namespace is an argparse error naming it, no traceback
        _generator().main(["--namespace", "truck2", "--output", "-"])


def test_every_layout_path_exists_in_a_recorded_bags_schema(graph_bag):
    bag, _ = graph_bag
    layout = json.loads(LAYOUT.read_text())
    with AnyReader([bag]) as reader:  # no default typestore: every type comes from the bag's own schemas
        types = {c.topic: c.msgtype for c in reader.connections}
        fielddefs = reader.typestore.fielddefs
        first = {}
        for connection, _, raw in reader.messages():
            first.setdefault(connection.topic, reader.deserialize(raw, connection.msgtype))
    raw_topics = [cfg["topicPath"] for pid, cfg in layout["configById"].items() if pid.startswith("RawMessages!")]
    assert raw_topics and all(t in types for t in raw_topics)
    paths = _plot_paths(layout)
    assert len(paths) >= 2 + 2 + 3 * 6
    for path, label in paths:
        topic, rest = path.split(".", 1)
        assert topic in types, f"{path}: the bag has no topic {topic} ({sorted(types)})"
        type_name, value, kind = types[topic], first[topic], None
        pos = 0
        rest = "." + rest
        while pos < len(rest):
            match = _STEP.match(rest, pos)
            assert match, f"{path}: cannot read {rest[pos:]!r}"
            pos = match.end()
            name, index = match.group(1), match.group(2)
            fields = dict(fielddefs[type_name][1])
            assert name in fields, f"{path}: {type_name} has no field {name!r} (it has {sorted(fields)})"
            node, detail = fields[name]
            value = getattr(value, name)
            if node in (Nodetype.ARRAY, Nodetype.SEQUENCE):
                assert index is not None, f"{path}: {name} is an array; a plot needs one element"
                assert int(index) < len(value), f"{path}: index {index} beyond the {len(value)} recorded"
                value = value[int(index)]
                node, detail = detail[0]
                if topic == topics.resolve(topics.PLANT_STATE) and name == "corners":
                    assert value.id == label, f"{path}: labelled {label!r}, the bag's corner there is {value.id}"
            else:
                assert index is None, f"{path}: {name} is not an array"
            if node == Nodetype.NAME:
                type_name, kind = detail, None
            else:
                kind = detail[0]
        assert kind in NUMERIC, f"{path} ends at {kind or type_name}, not a number a plot can draw"


def test_plant_state_recorded_over_dds_is_named_and_holds_the_live_record(graph_bag):
    bag, live = graph_bag
    assert BagReader(bag).topics[topics.resolve(topics.PLANT_STATE)].type_name == plant_state.TYPE
    with AnyReader([bag]) as reader:  # decoded from the stored schema by a reader that is not ours
        states = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages()
                  if c.topic == topics.resolve(topics.PLANT_STATE)]
    assert [s.step for s in states] == list(range(live.steps))
    assert all(s.commanded and s.header.frame_id == "base_link" for s in states)
    assert [c.id for c in states[0].corners] == list(live.record.corners)
    for s in states:
        step, row, commands = plant_state.row_from_message(s)
        for key, value in row.items():
            assert np.asarray(value).tobytes() == live.record.signals[key][step].tobytes(), (step, key)
        for key, values in commands.items():
            # bit for bit (the graph's record has NaN where a corner's valve answer carries no telemetry)
            assert (np.asarray(values, dtype=np.float64).tobytes()
                    == live.record.signals[key][step].astype(np.float64).tobytes()), (step, key)
    record, _, _ = record_from_bag(bag)  # and the report's own rebuild
    for key, values in live.record.signals.items():
        assert np.array_equal(record.signals[key], values, equal_nan=True), key
