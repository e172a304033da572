"""The study engine on a real Dask LocalCluster of 2 worker processes (issue 23 item 2).

(a) a 12-run study equals serial run_inproc bit for bit, row by row; (b) a worker killed mid-study has
its run retried elsewhere and the table is complete; (c) the CLI interrupted by SIGINT leaves a valid
table of every finished run, and the resumed study holds every run exactly once.
"""
from __future__ import annotations

import math
import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import cloudpickle
import pytest

import study_helpers
from vehicle_dcc.params import load_config
from vehicle_dcc.sim.engine import run_inproc
from vehicle_dcc.study.runner import DaskExecutor, open_executor, run_study
from vehicle_dcc.study.spec import load_spec
from vehicle_dcc.study.table import iter_rows, read_results

cloudpickle.register_pickle_by_value(study_helpers)   # the workers need not find the test folder

SPEC = """
name: twelve
controllers: [hps, dcc, mpid]
scenarios:
  - iso: {classes: [C], speeds_km_h: [40], seeds: [7100], duration_s: 2}
  - obstacle: {types: [bump], heights_m: [0.08], lengths_m: [1.0], speeds_km_h: [20], duration_s: 2}
parameters:
  grid:
    tolerances.bulk_modulus_factor: [0.9, 1.1]
"""


@pytest.fixture(scope="module")
def executor():
    with open_executor(2) as ex:
        assert len(ex.client.nthreads()) == 2
        yield ex


def _spec(tmp_path, text=SPEC, name="spec.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return load_spec(path)


def _same(a, b) -> bool:
    return a == b or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b))


def _serial_metrics(task):
    factor = task.labels["param.tolerances.bulk_modulus_factor"]
    config = load_config().replace(tolerances={"bulk_modulus_factor": factor})
    return run_inproc(config, task.scenario, task.controller).metrics


def test_a_twelve_run_study_equals_serial_run_inproc_bit_for_bit(tmp_path, executor):
    spec = _spec(tmp_path)
    tasks = {t.key: t for t in spec.tasks()}
    assert len(tasks) == 12
    counts = run_study(spec, tmp_path / "out.parquet", executor)
    assert counts["done"] == 12 and counts["failed"] == 0 and counts["rows"] == 12
    rows = list(iter_rows(read_results(tmp_path / "out.parquet")))
    assert sorted(r["key"] for r in rows) == sorted(tasks)
    for row in rows:
        task = tasks[row["key"]]
        assert row["error"] is None and row["controller"] == task.controller
        assert row["scenario"] == task.scenario.name and row["version"]
        serial = _serial_metrics(task)
        compared = 0
        for name, value in serial.items():
            items = value.items() if isinstance(value, dict) else [(None, value)]
            for corner, v in items:
                column = f"metric.{name}" if corner is None else f"metric.{name}.{corner}"
                assert _same(row[column], v), (task.controller, task.scenario.name, column, row[column], v)
                compared += 1
        assert compared > 40


def test_a_worker_killed_mid_study_has_its_run_retried_and_the_table_is_complete(tmp_path, executor):
    spec = _spec(tmp_path, SPEC.replace("[0.9, 1.1]", "[0.95, 1.05]"))
    tasks = {t.key: t for t in spec.tasks()}
    victim = sorted(tasks)[5]
    marker = tmp_path / "killed.pid"
    before = set(executor.client.run(os.getpid).values())
    killer = DaskExecutor(executor.client, fn=study_helpers.KillOnce(victim, str(marker)))
    counts = run_study(spec, tmp_path / "out.parquet", killer)
    killed = study_helpers.killed_pid(str(marker))
    assert killed in before                       # one of the cluster's worker processes died running it
    executor.client.wait_for_workers(2)
    assert killed not in set(executor.client.run(os.getpid).values())   # its nanny started a new one
    assert counts["done"] == 12 and counts["failed"] == 0
    rows = {r["key"]: r for r in iter_rows(read_results(tmp_path / "out.parquet"))}
    assert set(rows) == set(tasks) and all(r["error"] is None for r in rows.values())
    retried = rows[victim]
    for name, value in _serial_metrics(tasks[victim]).items():
        if not isinstance(value, dict):
            assert _same(retried[f"metric.{name}"], value), name


INTERRUPTED = """
name: interrupted
controllers: [hps]
scenarios:
  - iso: {classes: [A, B, C], speeds_km_h: [20, 40], seeds: {start: 7200, count: 5}, duration_s: 1}
"""


def _cli(*args):
    return [sys.executable, "-m", "vehicle_dcc.cli", "study", *args]


def test_sigint_leaves_every_finished_row_and_the_resumed_table_holds_each_run_once(tmp_path):
    spec_path = tmp_path / "interrupted.yaml"
    spec_path.write_text(INTERRUPTED)
    keys = {t.key for t in load_spec(spec_path).tasks()}
    assert len(keys) == 30
    out = tmp_path / "out.parquet"
    argv = _cli(str(spec_path), "--out", str(out), "--workers", "2", "--batch-rows", "1", "--progress-interval", "0")
    reported = 0
    with subprocess.Popen(argv, stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True) as proc:
        for line in proc.stderr:          # a line per finished run, printed once its row is on disk
            found = re.search(r": (\d+)/30 runs", line)
            if found and int(found.group(1)) >= 3:
                reported = int(found.group(1))
                proc.send_signal(signal.SIGINT)
                break
        rest_err = proc.stderr.read()
        proc.wait()
    assert reported >= 3, rest_err
    assert proc.returncode == 130, rest_err          # stopped by the interrupt, not finished
    held = re.search(r"holds (\d+) rows", rest_err)
    assert held and "interrupted" in rest_err, rest_err
    table = read_results(out)
    first = table.column("key").to_pylist()
    assert len(first) == int(held.group(1)) >= reported and len(set(first)) == len(first)
    assert set(first) <= keys and len(first) < 30
    import pyarrow.parquet as pq

    assert pq.read_table(out).num_rows == len(first)   # the file itself, not only the reader, holds them

    again = subprocess.run(argv, capture_output=True, text=True)
    assert again.returncode == 0, again.stderr
    assert f"({len(first)} already in the table, {30 - len(first)} done now, 0 failed)" in again.stdout
    final = pq.read_table(out).column("key").to_pylist()
    assert len(final) == 30 and set(final) == keys
    assert not (tmp_path / "out.parquet.parts").exists()
