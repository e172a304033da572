"""Pins for every published comparison number (issue 25 item 3).

docs/data/results.json holds the metrics of every run the README and docs/results.md print (written by
``tools/results_tables.py --run``). These tests check both directions: fresh in-process runs give the
JSON's numbers to relative 1e-9, and the tables in the docs are the ones the JSON generates. A change
in behaviour therefore fails here and shows, after ``--run --write``, as a diff in one JSON file.
The ideal_stroke_servo profile also anchors the ideal-actuator releases: its numbers are theirs.
The issue targets are separate specification tests (test_control_targets.py, test_realistic_targets.py).
"""
from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("results_tables", ROOT / "tools" / "results_tables.py")
results_tables = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(results_tables)
PINNED = json.loads(results_tables.RESULTS_JSON.read_text())

pytestmark = pytest.mark.control_quality


def _close(a: float, b: float) -> bool:
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12)


@pytest.mark.parametrize("profile", list(results_tables.PROFILES))
@pytest.mark.parametrize("scenario", results_tables.SCENARIOS)
def test_fresh_runs_give_the_published_numbers(profile, scenario):
    for controller in results_tables.CONTROLLERS:
        fresh = results_tables.run_metrics(profile, scenario, controller)
        pinned = PINNED["metrics"][profile][scenario][controller]
        assert set(fresh) == set(pinned)
        off = {}
        for key, value in fresh.items():
            if isinstance(value, dict):
                off.update({f"{key}.{c}": (v, pinned[key][c]) for c, v in value.items() if not _close(v, pinned[key][c])})
            elif not _close(value, pinned[key]):
                off[key] = (value, pinned[key])
        assert not off, f"{profile}/{scenario}/{controller}: (fresh, pinned) {off}"


def test_the_tables_in_the_docs_are_the_pinned_numbers():
    generated = results_tables.blocks(PINNED, results_tables.load_margins())
    for path in results_tables.DOCS:
        text = path.read_text()
        assert "<!-- results:" in text, f"{path.name} has no generated results table"
        assert results_tables.replace_blocks(text, generated) == text, \
            f"{path.name}: a results table differs from docs/data/results.json (tools/results_tables.py --write)"


SWEEP_ROADS = {road.name: road for road in results_tables.sweep_roads()}


@pytest.mark.parametrize("name", list(SWEEP_ROADS))
def test_fresh_sweep_runs_give_the_published_numbers(name):
    pinned = PINNED["sweep"][name]
    for controller in ("hps", "dcc"):
        fresh = results_tables.run_sweep_metrics(SWEEP_ROADS[name], controller)
        off = {k: (v, pinned[controller][k]) for k, v in fresh.items() if not _close(v, pinned[controller][k])}
        assert not off, f"{name}/{controller}: (fresh, pinned) {off}"
