"""The study driver keeps nothing per run, so its memory stays flat over a study of any length (issue 23).

(a) In this process (no Dask): the memory that the package's own code allocated and still holds falls between
the 200th and the 600th row of a study by the keys sent in between, and grows by nothing (tracemalloc: a count
of live allocations, the same on every run; no RSS, no clock). The keys still to run are one set, built before
the study and emptied as the runs are sent; a set of the keys seen instead would add ~0.2 KiB a run.
(b) On a 2-worker LocalCluster as the engine starts it: after a study of 48 runs, one per Dask task, the
driver (the client, and the cluster's scheduler, which lives in it) holds at most a window's worth of the
study's runs, and none of Dask's batched connections keeps a log of what it sent. At Dask's default
(distributed.admin.low-level-log-length 1000) each connection keeps its last 1000 batches, the scheduler's to a
worker holding that worker's tasks whole: every run of a 10 000-run study stayed in the driver.
"""
from __future__ import annotations

import gc
import tracemalloc
from pathlib import Path

import cloudpickle

import study_helpers
from vehicle_dcc.sim.batch import RunTask
from vehicle_dcc.study.runner import DaskExecutor, InProcessExecutor, open_executor, run_study
from vehicle_dcc.study.spec import spec_from_mapping

cloudpickle.register_pickle_by_value(study_helpers)   # the workers need not find the test folder


def _draws(n: int, seed: int):
    return spec_from_mapping({"name": "flat", "controllers": ["hps"],
                              "scenarios": [{"obstacle": {"types": ["bump"], "heights_m": [0.05], "lengths_m": [1.0],
                                                          "speeds_km_h": [20], "duration_s": 0.2}}],
                              "parameters": {"random": {"draws": n, "seed": seed, "axes": {
                                  "tolerances.bulk_modulus_factor": {"distribution": "uniform", "low": 0.7,
                                                                     "high": 1.3}}}}},
                             source="test", spec_dir=Path(__file__).parent, default_name="flat")


def test_the_package_holds_no_more_memory_after_600_rows_than_after_200(tmp_path):
    spec = _draws(600, 5)
    held: dict[int, int] = {}
    rows = [0]
    ours = [tracemalloc.Filter(True, "*/vehicle_dcc/*")]

    def on_row(_row):
        rows[0] += 1
        if rows[0] in (200, 600):     # each just after a batch of 100 rows went to disk (nothing buffered)
            gc.collect()
            held[rows[0]] = sum(s.size for s in tracemalloc.take_snapshot().filter_traces(ours).statistics("filename"))

    tracemalloc.start(1)
    try:
        counts = run_study(spec, tmp_path / "out.parquet", InProcessExecutor(study_helpers.Instant()),
                           batch_rows=100, flush_s=1e9, on_row=on_row)
    finally:
        tracemalloc.stop()
    assert counts["done"] == 600 and counts["rows"] == 600
    # down by the 400 keys taken out of the set of runs to do (~113 B each), so up by nothing else
    assert held[600] - held[200] <= -400 * 100, held


def test_the_driver_holds_at_most_a_window_of_runs_and_dask_logs_no_messages(tmp_path):
    spec = _draws(48, 6)
    keys = {t.key for t in spec.tasks()}
    assert len(keys) == 48
    with open_executor(2) as executor:
        engine = DaskExecutor(executor.client, fn=study_helpers.Instant(), runs_per_task=1)
        counts = run_study(spec, tmp_path / "out.parquet", engine)
        assert counts["done"] == 48 and engine.tasks_submitted == 48
        gc.collect()
        # the scheduler may not have forgotten the last tasks yet (their release is on its way), never more:
        # each task is submitted after the release of the one received before it, on the same connection
        alive = sum(1 for o in gc.get_objects() if isinstance(o, RunTask) and o.key in keys)
        assert alive <= engine.window, (alive, engine.window)
        scheduler = executor.client.cluster.scheduler
        sends = [executor.client.scheduler_comm, *scheduler.stream_comms.values(), *scheduler.client_comms.values()]
        assert len(sends) >= 4 and sum(s.message_count for s in sends) > 48
        assert [len(s.recent_message_log) for s in sends] == [0] * len(sends)
        assert len(scheduler.transition_log) == 0


def test_a_study_on_a_running_scheduler_logs_nothing_in_the_driver_while_that_scheduler_keeps_its_settings(tmp_path):
    from distributed import LocalCluster

    spec = _draws(6, 7)
    # someone's cluster, at Dask's defaults (its worker a thread of this process: the runs run nothing)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=":0") as cluster, \
            open_executor(scheduler=cluster.scheduler_address) as executor:
        engine = DaskExecutor(executor.client, fn=study_helpers.Instant(), runs_per_task=1)
        assert run_study(spec, tmp_path / "out.parquet", engine)["done"] == 6
        assert executor.client.scheduler_comm.message_count > 6
        assert len(executor.client.scheduler_comm.recent_message_log) == 0   # ours: the client, in the driver
        # its own settings: its connection to its worker, made before ours, logs what it sent
        theirs = list(cluster.scheduler.stream_comms.values())
        assert theirs and all(len(s.recent_message_log) > 0 for s in theirs)
