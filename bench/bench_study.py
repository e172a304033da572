"""Benchmark: the study engine's figures (issue 23 item 2): driver memory over a 10 000-run study, throughput on 2 Dask
workers against 1, and the engine's overhead per run. Writes docs/data/study_bench.json.

Run alone from the repository root, on a machine with nothing else running (a few minutes on two cores):

    .venv/bin/python bench/bench_study.py [--runs 10000] [--throughput-runs 200] [--runs-per-task N]
        [--json docs/data/study_bench.json]

The engine is run as ``vehicle-dcc study`` runs it: its LocalCluster (vehicle_dcc.study.runner.open_executor,
with its Dask settings) and chunks of runs sized automatically, or ``--runs-per-task N`` for all three
studies (to compare with N = 1, one run per Dask task as before chunking). The chunking is in the JSON:
the Dask tasks each study sent and their mean runs per task.

1. Memory: a study of ``--runs`` HPS runs of a 0.2 s bump (each a few tens of ms, so the study is mostly
   the engine: submission, results, the table), one seeded draw of the plant's bulk-modulus factor per run,
   on a LocalCluster of 2 workers, through ``run_study`` exactly as ``vehicle-dcc study`` runs it. The
   driver's resident memory (scheduler included: a LocalCluster's scheduler lives in the driver) is read
   when 10 %, 50 % and all of the rows are in, after the final compaction, and every 0.25 s for the largest.
2. Throughput: ``--throughput-runs`` DCC runs of a 10 s ISO 8608 class C road at 40 km/h (the sweep's run)
   on a LocalCluster of 1 worker, then of 2 workers, each after every worker has done one warm-up run (its
   imports and numba's cached kernels). Runs per second of wall time, and their ratio.
   The rate is the steady one, from the first task's rows received to the last task's (the runs of the
   first task, done before that, not counted); the study's fixed costs (the keys, the first hand-over, the
   final compaction) are reported apart. Beside it, the cores' worth of CPU the
   runs obtained (their CPU time over the steady wall time): on a machine others share, 2 workers get less
   than 2 cores, and that, not the engine, is what then caps the ratio.
   The ceiling, in the same run: the same runs without Dask, in 1 and then 2 plain processes at once (spawned
   as Dask spawns its workers, with the environment its nannies give them), each process doing its share one
   run after another through run_task, as a worker does. Two against one is the ratio this machine allows
   (two busy cores may each run slower than one alone: shared caches, memory, clocks, a host's other
   guests); Dask's ratio is read against it (``ratio_of_ceiling``). A run's CPU time with every worker busy
   against alone is in ``run_cpu_growth``, for both.
3. Overhead per run, on the 1-worker study, two ways. Wall: the steady wall time per run minus the run
   itself (``run_time_s``, measured inside the worker around building, stepping and the metrics), over the
   run itself: Dask's hand-over, serialising the task and its outcome, the gaps the window leaves; a busy
   machine inflates it (the driver waits for a core). CPU: the workers' CPU time beside their runs' own
   plus the driver's (a LocalCluster's scheduler included), over the runs' CPU time (``run_cpu_s``); load
   does not inflate it. The driver's share is taken over the steady span, as the wall figure is
   (``cpu_overhead_fraction_steady``), and over the whole study, its start and end included
   (``cpu_overhead_fraction``); the first is the per-run figure.

The machine is shared: the load average before and after is in the JSON, and a busy machine lowers the
throughput ratio (the two workers then share cores with other work).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import psutil

ROOT = Path(__file__).resolve().parent.parent


def _spec(doc: dict):
    from vehicle_dcc.study.spec import spec_from_mapping

    return spec_from_mapping(doc, source="bench", spec_dir=ROOT, default_name="bench")


class _Received:
    """The executor ``inner``, noting for every Dask task received: (time, runs, their run time, their CPU time,
    the driver's CPU time so far)."""

    def __init__(self, inner) -> None:
        self.inner = inner
        self.chunks: list[tuple[float, int, float, float, float]] = []

    def imap_chunks(self, tasks, total=None):
        for received in self.inner.imap_chunks(tasks, total):
            self.chunks.append((time.monotonic(), len(received), sum(o["run_time_s"] for _, o in received),
                                sum(o["run_cpu_s"] for _, o in received), time.process_time()))
            yield received

    def chunking(self) -> dict:
        return {"runs_per_task_setting": self.inner.runs_per_task or "auto", "tasks": self.inner.tasks_submitted,
                "runs_per_task": self.inner.runs_submitted / max(1, self.inner.tasks_submitted)}


def memory_study(runs: int, workers: int, runs_per_task: int | None) -> dict:
    from vehicle_dcc.study.runner import open_executor, run_study

    spec = _spec({"name": "bench_memory", "controllers": ["hps"],
                  "scenarios": [{"obstacle": {"types": ["bump"], "heights_m": [0.05], "lengths_m": [1.0],
                                              "speeds_km_h": [20], "duration_s": 0.2}}],
                  "parameters": {"random": {"draws": runs, "seed": 23, "axes": {
                      "tolerances.bulk_modulus_factor": {"distribution": "uniform", "low": 0.7, "high": 1.3}}}}})
    me = psutil.Process()
    samples: list[tuple[float, int, int]] = []   # (time, rows in, rss)
    rows = [0]
    stop = threading.Event()

    def sample():
        while not stop.is_set():
            samples.append((time.monotonic(), rows[0], me.memory_info().rss))
            stop.wait(0.25)

    marks: dict[str, int] = {}

    def on_row(_row):
        rows[0] += 1
        for name, at in (("10", runs // 10), ("50", runs // 2), ("100", runs)):
            if rows[0] == at:
                marks[name] = me.memory_info().rss

    with tempfile.TemporaryDirectory() as tmp, open_executor(workers, runs_per_task=runs_per_task) as executor:
        executor.client.run(_warm_up)
        thread = threading.Thread(target=sample, daemon=True)
        cpu0, t0 = me.cpu_times(), time.monotonic()
        thread.start()
        received = _Received(executor)
        counts = run_study(spec, Path(tmp) / "memory.parquet", received, on_row=on_row)
        elapsed = time.monotonic() - t0
        cpu1 = me.cpu_times()
        stop.set()
        thread.join()
        size = (Path(tmp) / "memory.parquet").stat().st_size
    mib = 1 / 2**20
    return {"runs": runs, "workers": workers, "rows": counts["rows"], "failed": counts["failed"],
            "elapsed_s": elapsed, "runs_per_s": runs / elapsed,
            "driver_cpu_s_per_run": (cpu1.user + cpu1.system - cpu0.user - cpu0.system) / runs,
            "rss_mib_at_10_percent": marks["10"] * mib, "rss_mib_at_50_percent": marks["50"] * mib,
            "rss_mib_at_last_row": marks["100"] * mib, "rss_mib_after_compaction": samples[-1][2] * mib,
            "rss_mib_max": max(s[2] for s in samples) * mib,
            "rss_mib_growth_10_to_100_percent": (marks["100"] - marks["10"]) * mib,
            "table_bytes": size, **received.chunking(),
            "rss_trace_mib": [[round(t - samples[0][0], 2), n, round(r * mib, 1)]
                              for t, n, r in samples[:: max(1, len(samples) // 60)]]}


def _warm_up():
    """One short run in a worker: its imports and numba's cached kernels, before anything is timed."""
    from vehicle_dcc.params import load_config
    from vehicle_dcc.sim.batch import RunTask, run_task
    from vehicle_dcc.sim.road_families import iso_road

    run_task(RunTask.make("dcc", load_config(), iso_road("C", 40.0, 1, duration_s=0.2)))
    return os.getpid()


def _cpu_s() -> float:
    """This process's CPU time (user + system) [s]; run on every worker through client.run."""
    t = psutil.Process().cpu_times()
    return t.user + t.system


def _throughput_spec(runs: int):
    return _spec({"name": "bench_throughput", "controllers": ["dcc"],
                  "scenarios": [{"iso": {"classes": ["C"], "speeds_km_h": [40], "seeds": {"start": 8000, "count": runs},
                                         "duration_s": 10}}]})


def throughput(runs: int, workers: int, runs_per_task: int | None) -> dict:
    from vehicle_dcc.study.runner import open_executor, run_study

    spec = _throughput_spec(runs)
    with tempfile.TemporaryDirectory() as tmp, open_executor(workers, runs_per_task=runs_per_task) as executor:
        executor.client.run(_warm_up)
        received = _Received(executor)
        workers_cpu0, driver_cpu0 = sum(executor.client.run(_cpu_s).values()), _cpu_s()
        t0 = time.monotonic()
        counts = run_study(spec, Path(tmp) / "throughput.parquet", received)
        elapsed = time.monotonic() - t0
        workers_cpu = sum(executor.client.run(_cpu_s).values()) - workers_cpu0
        driver_cpu = _cpu_s() - driver_cpu0
    chunks = received.chunks
    runs_cpu = sum(c[3] for c in chunks)
    run_time = sum(c[2] for c in chunks)
    # In CPU time, which the other work on a shared machine does not inflate: what the workers spent beside
    # the runs themselves (unpickling tasks, pickling outcomes, their event loops) and what the driver spent
    # (the scheduler of a LocalCluster included), over the runs' own CPU time.
    cpu_overhead = (workers_cpu - runs_cpu + driver_cpu) / runs_cpu
    # Steady state: from the first task's rows received to the last task's, so the study's start (keys, the
    # first hand-over) and end (the final compaction) are counted apart, as fixed costs, not spread over the
    # runs. The runs of the first task were done before that span: not counted in it.
    span = chunks[-1][0] - chunks[0][0]
    steady_runs = runs - chunks[0][1]
    steady = span / steady_runs
    # The driver's CPU over the same steady span, per run (what one more run costs it): the study's start and
    # end (the keys, the final compaction) are per study, not per run. The workers' CPU beside the runs is
    # taken over the whole study (client.run cannot read it mid-study without adding to it), so it errs high.
    driver_steady = (chunks[-1][4] - chunks[0][4]) / steady_runs
    steady_cpu = sum(c[3] for c in chunks[1:])     # the runs received over the steady span
    cpu_overhead_steady = ((workers_cpu - runs_cpu) / runs + driver_steady) / (steady_cpu / steady_runs)
    mean_run = run_time / runs
    per_run = steady * workers
    return {"workers": workers, "runs": runs, "failed": counts["failed"], "elapsed_s": elapsed,
            "runs_per_s": steady_runs / span, "runs_per_s_whole_study": runs / elapsed,
            "mean_run_time_s": mean_run, "mean_run_cpu_s": runs_cpu / runs,
            # cores' worth of CPU the runs got while the study ran: <= workers; less on a busy machine
            "cores_obtained": steady_cpu / span,
            "wall_per_run_per_worker_s": per_run,
            "overhead_fraction": per_run / mean_run - 1.0,
            "cpu_overhead_fraction": cpu_overhead, "worker_cpu_beside_runs_s_per_run": (workers_cpu - runs_cpu) / runs,
            "driver_cpu_s_per_run": driver_cpu / runs,
            "cpu_overhead_fraction_steady": cpu_overhead_steady, "driver_cpu_s_per_run_steady": driver_steady,
            # beside the steady span and the first task's runs (before it): the keys, hand-overs, compaction
            "fixed_cost_s": elapsed - span - chunks[0][2],
            **received.chunking()}


def _plain_process(tasks, barrier, queue) -> None:
    """One process of the ceiling: a warm-up run, then (once every process is warm) ``tasks`` one after the
    other through run_task, the function a Dask worker calls for a run. Puts, for each run, (its end on the
    monotonic clock, shared by the processes; run_time_s, run_cpu_s, failed) on ``queue``."""
    from vehicle_dcc.sim.batch import run_task

    _warm_up()
    barrier.wait()
    done = []
    for task in tasks:
        outcome = run_task(task)
        done.append((time.monotonic(), outcome["run_time_s"], outcome["run_cpu_s"], outcome["error"] is not None))
    queue.put(done)


def ceiling(runs: int, processes: int) -> dict:
    """The throughput study's runs without Dask: ``processes`` plain processes at once (spawned, with the
    environment Dask's nannies give their workers), process i doing runs i, i + processes, ... one after the
    other. Each process's rate is the steady one, from its first run's end to its last's (as the Dask studies'
    rates leave out their first task); the rate is their sum. Two of them against one is the ratio this machine
    allows two workers, whatever the engine does."""
    import multiprocessing

    import dask
    import distributed  # noqa: F401 - its settings' defaults (the nannies' environment) into dask.config

    tasks = list(_throughput_spec(runs).tasks())
    context = multiprocessing.get_context("spawn")   # as Dask starts its workers
    barrier, queue = context.Barrier(processes), context.Queue()
    environ = {k: str(v) for k, v in dask.config.get("distributed.nanny.pre-spawn-environ").items()}
    saved = {k: os.environ.get(k) for k in environ}
    os.environ.update(environ)   # a spawned process starts with the environment it was started in
    try:
        children = [context.Process(target=_plain_process, args=(tasks[i::processes], barrier, queue))
                    for i in range(processes)]
        for child in children:
            child.start()
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    done = [queue.get() for _ in children]
    for child in children:
        child.join()
    spans = [(d[-1][0] - d[0][0], len(d) - 1) for d in done]
    span = max(d[-1][0] for d in done) - min(d[0][0] for d in done)
    every = [run for d in done for run in d]
    steady = [run for d in done for run in d[1:]]
    return {"processes": processes, "runs": len(every), "failed": sum(r[3] for r in every),
            "runs_per_s": sum(n / t for t, n in spans),
            "mean_run_time_s": sum(r[1] for r in every) / len(every),
            "mean_run_cpu_s": sum(r[2] for r in every) / len(every),
            # cores' worth of CPU the runs got while all the processes ran: <= processes
            "cores_obtained": sum(r[2] for r in steady) / span}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=10_000, help="runs of the memory study (default 10000)")
    parser.add_argument("--throughput-runs", type=int, default=200, help="runs of each throughput study (default 200)")
    parser.add_argument("--runs-per-task", type=int, default=None,
                        help="runs per Dask task in every study (default: the engine chooses, as vehicle-dcc study)")
    parser.add_argument("--json", default=str(ROOT / "docs" / "data" / "study_bench.json"))
    args = parser.parse_args()
    from vehicle_dcc import __version__

    from vehicle_dcc.study.runner import LOCAL_CLUSTER_CONFIG, check_runs_per_task

    check_runs_per_task(args.runs_per_task)
    # the driver's one-off imports (the table's), as the workers' warm-up run: not the first study's runs' cost
    import vehicle_dcc.study.table  # noqa: F401
    import pyarrow.parquet  # noqa: F401

    load_before = os.getloadavg()
    one = throughput(args.throughput_runs, 1, args.runs_per_task)
    print(f"1 worker : {one['runs_per_s']:.2f} runs/s ({one['runs']} DCC runs of 10 s ISO C 40 km/h, mean run "
          f"{one['mean_run_time_s'] * 1e3:.0f} ms); engine overhead per run {100 * one['overhead_fraction']:.1f} % "
          f"of the run in wall time, {100 * one['cpu_overhead_fraction_steady']:.1f} % in CPU time (workers "
          f"{1e3 * one['worker_cpu_beside_runs_s_per_run']:.1f} ms, driver {1e3 * one['driver_cpu_s_per_run_steady']:.1f} "
          f"ms per run; over the whole study, its start and end included, {100 * one['cpu_overhead_fraction']:.1f} % "
          f"and driver {1e3 * one['driver_cpu_s_per_run']:.1f} ms); fixed cost of the study {one['fixed_cost_s']:.2f} s; "
          f"{one['tasks']} Dask tasks, "
          f"{one['runs_per_task']:.1f} runs per task", flush=True)
    two = throughput(args.throughput_runs, 2, args.runs_per_task)
    ratio = two["runs_per_s"] / one["runs_per_s"]
    print(f"2 workers: {two['runs_per_s']:.2f} runs/s, {ratio:.2f}x one worker (target >= 1.8x); overhead per run "
          f"{100 * two['overhead_fraction']:.1f} %; the runs got {one['cores_obtained']:.2f} cores' worth of CPU on 1 "
          f"worker, {two['cores_obtained']:.2f} on 2; {two['tasks']} Dask tasks, {two['runs_per_task']:.1f} runs per "
          f"task", flush=True)
    plain_one = ceiling(args.throughput_runs, 1)
    plain_two = ceiling(args.throughput_runs, 2)
    plain_ratio = plain_two["runs_per_s"] / plain_one["runs_per_s"]
    print(f"plain processes, no Dask (the same runs): 1 process {plain_one['runs_per_s']:.2f} runs/s, 2 processes "
          f"{plain_two['runs_per_s']:.2f} runs/s: {plain_ratio:.2f}x, the ratio this machine allows (Dask's "
          f"{ratio:.2f}x is {ratio / plain_ratio:.2f} of it); a run's CPU time {plain_one['mean_run_cpu_s'] * 1e3:.0f} ms "
          f"alone, {plain_two['mean_run_cpu_s'] * 1e3:.0f} ms with both processes busy "
          f"({100 * (plain_two['mean_run_cpu_s'] / plain_one['mean_run_cpu_s'] - 1):+.1f} %; on Dask "
          f"{100 * (two['mean_run_cpu_s'] / one['mean_run_cpu_s'] - 1):+.1f} %); the runs got "
          f"{plain_one['cores_obtained']:.2f} and {plain_two['cores_obtained']:.2f} cores", flush=True)
    memory = memory_study(args.runs, 2, args.runs_per_task)
    print(f"memory: {memory['runs']} runs in {memory['elapsed_s']:.0f} s ({memory['runs_per_s']:.1f} runs/s, driver "
          f"{memory['driver_cpu_s_per_run'] * 1e3:.2f} ms CPU per run); driver RSS {memory['rss_mib_at_10_percent']:.0f} "
          f"MiB at 10 % of the rows, {memory['rss_mib_at_50_percent']:.0f} at 50 %, {memory['rss_mib_at_last_row']:.0f} "
          f"at the last, {memory['rss_mib_after_compaction']:.0f} after the final compaction, max "
          f"{memory['rss_mib_max']:.0f} MiB; table {memory['table_bytes'] / 1e6:.1f} MB; {memory['tasks']} Dask "
          f"tasks, {memory['runs_per_task']:.1f} runs per task", flush=True)
    load_after = os.getloadavg()
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    doc = {"command": "bench/bench_study.py" + "".join(f" {a}" for a in sys.argv[1:]), "version": __version__,
           "commit": commit, "date": time.strftime("%Y-%m-%d"), "cores": len(os.sched_getaffinity(0)),
           "load_average_before": load_before, "load_average_after": load_after,
           "throughput": {"one_worker": one, "two_workers": two, "ratio": ratio, "target_ratio": 1.8,
                          # the machine's own ceiling for the ratio: the same runs in plain processes, no Dask
                          "ceiling": {"one_process": plain_one, "two_processes": plain_two, "ratio": plain_ratio},
                          "ratio_of_ceiling": ratio / plain_ratio,
                          # a run's CPU time with every worker busy over alone - 1: the cost of sharing the machine
                          "run_cpu_growth": {"dask": two["mean_run_cpu_s"] / one["mean_run_cpu_s"] - 1.0,
                                             "plain": plain_two["mean_run_cpu_s"] / plain_one["mean_run_cpu_s"] - 1.0}},
           "overhead_target_fraction": 0.05, "memory": memory,
           "engine": {"runs_per_task": args.runs_per_task or "auto", "local_cluster_dask_config": LOCAL_CLUSTER_CONFIG}}
    Path(args.json).write_text(json.dumps(doc, indent=1) + "\n")
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
