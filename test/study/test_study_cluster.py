"""The study engine on a real Dask LocalCluster of 2 worker processes (issue 23).

(a) a 12-run study equals serial run_inproc bit for bit, row by row, one run per task (a small study) and
in chunks of 5 (the last one partial), its progress counting runs; (b) a worker killed mid-study has its
task retried elsewhere and the table is complete, chunk-mates included; a run that kills its worker every
time costs only its own row: its chunk is split and the others succeed; (c) a run that raises inside a
chunk is its own error row, and a resume runs just the failed runs (a partial chunk); (d) the automatic
chunk sizes, with the run time pinned, group runs and still deliver every row; (e) the CLI interrupted by
SIGINT leaves a valid table of every finished run, and the resumed study holds every run exactly once.
"""
from __future__ import annotations

import io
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
from vehicle_dcc.study.runner import DaskExecutor, Progress, open_executor, run_study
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


@pytest.mark.parametrize("runs_per_task, tasks_sent", [(None, 12), (5, 3)])
def test_a_twelve_run_study_equals_serial_run_inproc_bit_for_bit(tmp_path, executor, runs_per_task, tasks_sent):
    spec = _spec(tmp_path)
    tasks = {t.key: t for t in spec.tasks()}
    assert len(tasks) == 12
    engine = DaskExecutor(executor.client, runs_per_task=runs_per_task)
    stream = io.StringIO()
    progress = Progress("twelve", 0, stream=stream, tty=False, interval_s=0.0)
    counts = run_study(spec, tmp_path / "out.parquet", engine, progress=progress)
    assert counts["done"] == 12 and counts["failed"] == 0 and counts["rows"] == 12
    # automatic: 12 runs on 2 workers are too few to share out in chunks, one run per task; else 5 + 5 + 2
    assert (engine.tasks_submitted, engine.runs_submitted) == (tasks_sent, 12)
    lines = stream.getvalue().splitlines()     # a line per finished run, counted in runs, not tasks
    assert len(lines) == 12 and lines[-1].startswith("twelve: 12/12 runs (12 done, 0 failed)"), lines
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


@pytest.mark.parametrize("runs_per_task", [None, 4])
def test_a_worker_killed_mid_study_has_its_run_retried_and_the_table_is_complete(tmp_path, executor, runs_per_task):
    spec = _spec(tmp_path, SPEC.replace("[0.9, 1.1]", "[0.95, 1.05]"))
    tasks = {t.key: t for t in spec.tasks()}
    victim = sorted(tasks)[5]
    marker = tmp_path / "killed.pid"
    before = set(executor.client.run(os.getpid).values())
    killer = DaskExecutor(executor.client, fn=study_helpers.KillOnce(victim, str(marker)), runs_per_task=runs_per_task)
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


def test_a_run_that_kills_its_worker_every_time_costs_only_its_own_row(tmp_path, executor):
    spec = _spec(tmp_path, SPEC.replace("[hps, dcc, mpid]", "[hps]").replace("[0.9, 1.1]", "[0.85, 1.15]"))
    order = [t.key for t in spec.tasks()]
    assert len(order) == 4
    victim = order[1]                       # inside the first chunk of 3, between two chunk-mates
    marker = tmp_path / "killed.pids"
    # Dask gives a task up the first time its worker dies; one task in flight, so no other task is on a
    # worker when it dies (a death counts against every task the worker holds)
    old = executor.client.run_on_scheduler(study_helpers.set_allowed_failures, 0)
    try:
        engine = DaskExecutor(executor.client, fn=study_helpers.KillAlways(victim, str(marker)), runs_per_task=3,
                              window=1)
        counts = run_study(spec, tmp_path / "out.parquet", engine)
    finally:
        executor.client.run_on_scheduler(study_helpers.set_allowed_failures, old)
    executor.client.wait_for_workers(2)
    assert len(marker.read_text().split()) == 2     # the chunk, then the run alone: two workers died
    # the chunk of 3 and the other of 1, then the chunk's runs one per task
    assert (engine.tasks_submitted, engine.runs_submitted) == (5, 7)
    assert counts["done"] == 3 and counts["failed"] == 1 and counts["rows"] == 4
    rows = {r["key"]: r for r in iter_rows(read_results(tmp_path / "out.parquet"))}
    assert set(rows) == set(order)
    assert rows[victim]["error"].startswith("KilledWorker"), rows[victim]["error"]
    for key in order:
        if key != victim:
            assert rows[key]["error"] is None and math.isfinite(rows[key]["metric.body_accel_rms"]), key


def test_a_run_that_raises_in_a_chunk_is_its_own_row_and_a_resume_runs_only_the_failed(tmp_path, executor):
    spec = _spec(tmp_path, SPEC.replace("[0.9, 1.1]", "[0.8, 1.2]"))
    order = [t.key for t in spec.tasks()]
    assert len(order) == 12
    victims = {order[1], order[6]}           # inside the first and the second chunk of 4
    out = tmp_path / "out.parquet"
    counts = run_study(spec, out, DaskExecutor(executor.client, fn=study_helpers.RaiseFor(victims), runs_per_task=4))
    assert counts["done"] == 10 and counts["failed"] == 2 and counts["rows"] == 12
    rows = {r["key"]: r for r in iter_rows(read_results(out))}
    assert set(rows) == set(order)
    for key, row in rows.items():
        if key in victims:                   # the run's own error, caught in the worker, with its traceback
            assert row["error"] == "RuntimeError: planted failure" and "planted failure" in row["error_traceback"]
            assert row["metric.body_accel_rms"] is None
        else:
            assert row["error"] is None and math.isfinite(row["metric.body_accel_rms"]), key
    again = DaskExecutor(executor.client, runs_per_task=4)
    counts = run_study(spec, out, again)      # the two failed runs: one task of 2, the last (partial) chunk
    assert (counts["skipped"], counts["done"], counts["failed"], counts["rows"]) == (10, 2, 0, 12)
    assert (again.tasks_submitted, again.runs_submitted) == (1, 2)
    import pyarrow.parquet as pq

    keys = pq.read_table(out).column("key").to_pylist()
    assert sorted(keys) == sorted(order)
    assert all(r["error"] is None for r in iter_rows(read_results(out)))


FORTY = """
name: forty
controllers: [hps]
scenarios:
  - obstacle: {types: [bump], heights_m: [0.04, 0.06, 0.08, 0.1], lengths_m: [1.0], speeds_km_h: [10, 20],
               duration_s: 1}
parameters:
  grid:
    tolerances.bulk_modulus_factor: [0.8, 0.9, 1.0, 1.1, 1.2]
"""


def test_automatic_chunks_group_runs_and_shrink_to_one_run_at_the_end(tmp_path, executor):
    spec = _spec(tmp_path, FORTY)
    keys = {t.key for t in spec.tasks()}
    assert len(keys) == 40
    # every run reported as 10 ms: 100 runs would be 1 s of work, so the chunks are set by what is left.
    # Window 8 (4 tasks per worker): the first 8 tasks, sent before any run came back, one run each; then
    # a quarter of what is left per worker: 32 // 8 = 4, 28 // 8 = 3, 3, 2, 2, 2, 2, then 14 tasks of one.
    engine = DaskExecutor(executor.client, fn=study_helpers.FixedRunTime(0.01))
    assert engine.window == 8
    counts = run_study(spec, tmp_path / "out.parquet", engine)
    assert counts["done"] == 40 and counts["failed"] == 0 and counts["rows"] == 40
    assert (engine.tasks_submitted, engine.runs_submitted) == (8 + 7 + 14, 40)
    rows = list(iter_rows(read_results(tmp_path / "out.parquet")))
    assert sorted(r["key"] for r in rows) == sorted(keys)
    assert all(r["error"] is None and math.isfinite(r["metric.body_accel_rms"]) for r in rows)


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
