"""The study engine: runs many :class:`~vehicle_dcc.sim.batch.RunTask` on Dask and streams their rows to a table.

Executors (:func:`open_executor`):

- ``workers=N`` (the CLI's default: one per core): a ``distributed.LocalCluster`` of N worker
  processes with one thread each, started here and closed at the end;
- ``scheduler="tcp://HOST:PORT"``: a cluster someone already runs (``dask scheduler`` and
  ``dask worker`` on any number of hosts, each with this package installed);
- ``workers=0``: every run in this process, one after the other (no Dask; tests and debugging).

Why Dask and not a pool of our own: its scheduler places work where a worker is free, a worker that
dies (killed, out of memory, a segfault in compiled code) has its runs rescheduled on the others
while its nanny starts a new one, its dashboard shows every worker's load and task stream, and the
same code runs on a laptop's cores or on a cluster that already exists, several machines included.

Runs go to the workers in chunks: one Dask task carries several runs (:func:`vehicle_dcc.sim.batch.run_chunk`),
so Dask's hand-over (a few ms of CPU in the driver and in the worker per task, whatever the task does)
is paid once per chunk, not once per run. :func:`auto_runs_per_task` sizes each chunk as it is
submitted: about :data:`TASK_TARGET_S` of work (from the run times measured so far), but small enough
that what is left still makes :data:`MIN_TASKS_PER_WORKER` tasks per worker, so the study's end is not
one worker finishing a long chunk while the others wait; the first tasks, submitted before any run time
is known, hold one run each, and so does every task of a study too small to share out otherwise.
``runs_per_task=N`` fixes the size instead (``vehicle-dcc study --runs-per-task N``). Each run keeps its
own outcome: a run that fails is its row's error and its chunk-mates' rows are unaffected; a chunk Dask
gives up on (its worker died ``allowed-failures`` times running it) is split and its runs are submitted
again one per task, so only the run that kills its worker ends as an error row.

Submission is bounded (:meth:`DaskExecutor.imap_unordered`): at most ``window`` tasks are in flight
(submitted, not yet received), and a new one is submitted for each one received, so a 10 000-run
study holds a window's worth of futures and chunks in the driver, never the whole study. The tasks
themselves are generated lazily from the spec, the keys still to run are one set that empties as they are
sent, and Dask's logs of the messages it sent are off (:data:`DRIVER_DASK_CONFIG`): the driver keeps
nothing of a run once its row is stored.

:func:`run_study` skips every run whose key the table already holds with a result (a rerun of the same
command resumes), writes each received row through :class:`vehicle_dcc.study.table.TableWriter`, and
turns Ctrl-C (SIGINT) into a clean stop: the rows received so far are written and folded into the
table before the KeyboardInterrupt goes on to the CLI. A SIGINT that arrives while a received chunk's
rows are being stored or a batch is being written waits until that is complete (:class:`_Interrupts`).
The runs of a chunk come back together: those of a chunk still running when the study stops are not
in the table (finished or not), and the next run of the command does them.
"""
from __future__ import annotations

import contextlib
import itertools
import math
import os
import signal
import sys
import threading
import time
from typing import Any, Callable, Iterable, Iterator

from ..errors import ConfigError
from ..sim.batch import RunTask, empty_outcome, error_text, run_chunk, run_task

DEFAULT_WINDOW_PER_WORKER = 4   # tasks in flight per worker thread: enough that no worker waits for the driver
TASK_TARGET_S = 1.0             # the work a chunk aims at: Dask's few ms per task are then well under 1 %
MIN_TASKS_PER_WORKER = 4        # of the runs not yet submitted, each worker still gets at least this many tasks
MAX_RUNS_PER_TASK = 100         # bounds the runs in flight (window x this) however short a run is
RUN_TIME_SAMPLES = 32           # the run time estimate: the median of the latest runs' (robust to a first,
                                # slower run per worker: imports, numba's cache)

# Dask's own periodic work in the LocalCluster the engine starts, slowed down. At Dask's defaults an idle
# LocalCluster of one worker costs ~3.5 % of a core in the driver (scheduler, client and nannies live there:
# event-loop ticks every 20 ms, system monitors every 0.5 s, the nannies' memory monitors every 0.1 s) and as
# much again in each worker (the same, and a profiler sampling its stack every 10 ms); measured on this
# project's 2-core machine, ~7 % of a core beside workers that run one run after another, more than the
# whole budget for the engine's overhead (5 % of the run). With these, ~1 %. What they give up: the
# dashboard's profile page, its CPU and memory plots every 5 s instead of 0.5 s, a worker over its memory
# limit stopped within 1 s instead of 0.1 s, and a blocked event loop noticed at 1 s resolution.
#
# Dask's logs for developers off (DRIVER_DASK_CONFIG). Each keeps the last ``distributed.admin.low-level-log-length``
# (1000) entries: every batch of messages a connection sent (BatchedSend.recent_message_log), the scheduler's
# transitions and events, a worker's stimuli. The scheduler's batches to a worker hold its tasks whole, and a task
# is a chunk of up to MAX_RUNS_PER_TASK runs, each with its full configuration; the client's batches hold the
# pickled chunks it submitted. 1000 batches are more than most studies send, so every run's task stayed in the
# driver: its RSS grew by 4.7-7.4 KiB a run (bench/bench_study.py, 2000 and 10 000 runs of 0.2 s); at 0 they keep
# nothing, and the same 10 000 runs took it from 245.6 MiB at 10 % of the rows to 246.0 at the last. What that
# gives up: Scheduler.story, Worker.story and Client.get_events come back empty.
DRIVER_DASK_CONFIG = {"distributed.admin.low-level-log-length": 0}
LOCAL_CLUSTER_CONFIG = {
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.profile.enabled": False,
    "distributed.worker.memory.monitor-interval": "1s",
    **DRIVER_DASK_CONFIG,
}


def auto_runs_per_task(run_time_s: float | None, remaining: int | None, workers: int) -> int:
    """The runs of the next task: about :data:`TASK_TARGET_S` of work at ``run_time_s`` a run (the current
    estimate; None before any run came back), at most ``remaining`` (runs not yet submitted; None if
    unknown) over :data:`MIN_TASKS_PER_WORKER` times ``workers``, at most :data:`MAX_RUNS_PER_TASK`, at
    least 1. Without an estimate or a count of what is left it is 1 (the runs spread over the workers as
    one run per task always did)."""
    if run_time_s is None or remaining is None or remaining <= 0:
        return 1
    by_time = int(TASK_TARGET_S / run_time_s) if run_time_s > 0 else MAX_RUNS_PER_TASK
    by_balance = remaining // (MIN_TASKS_PER_WORKER * max(1, workers))
    return max(1, min(by_time, by_balance, MAX_RUNS_PER_TASK))


def check_runs_per_task(value) -> int | None:
    """``value`` as a fixed chunk size (None: chosen automatically); a ConfigError naming a bad one."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ConfigError(f"--runs-per-task {value!r}: a whole number >= 1 (runs per Dask task; default: "
                          "chosen from the runs' length)")
    return value


def default_workers() -> int:
    """One worker per core this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


class InProcessExecutor:
    """Every run in this process, in order (``workers=0``)."""

    workers = 1
    description = "in this process"

    def __init__(self, fn: Callable[[RunTask], dict] = run_task) -> None:
        self.fn = fn

    def imap_chunks(self, tasks: Iterable[RunTask], total: int | None = None) -> Iterator[list[tuple[RunTask, dict]]]:
        for task in tasks:
            yield [(task, self.fn(task))]

    def imap_unordered(self, tasks: Iterable[RunTask], total: int | None = None) -> Iterator[tuple[RunTask, dict]]:
        for received in self.imap_chunks(tasks, total):
            yield from received

    def run_many(self, tasks: Iterable[RunTask], on_done: Callable[[int, int], None] | None = None) -> list[dict]:
        """Outcomes in task order (vehicle_dcc.sim.batch.run_serial's contract)."""
        return _in_order(self, tasks, on_done)


def _killed_outcome(task: RunTask, err: BaseException) -> dict:
    """The row of a run that Dask gave up on (its worker died ``allowed-failures`` times running it): its error
    written as any failing run's (sim.batch.error_text)."""
    return empty_outcome(task.key, error_text(err))


class DaskExecutor:
    """Runs on a Dask cluster through ``client``, several per task (module docstring), at most ``window``
    tasks in flight. ``runs_per_task``: a fixed chunk size, or None to choose each one automatically.
    ``tasks_submitted`` and ``runs_submitted`` count what the last :meth:`imap_unordered` sent."""

    def __init__(self, client, *, window: int | None = None, fn: Callable[[RunTask], dict] = run_task,
                 description: str = "", runs_per_task: int | None = None) -> None:
        self.client = client
        self.fn = fn
        threads = sum(client.nthreads().values()) or 1
        self.workers = threads
        self.window = window or DEFAULT_WINDOW_PER_WORKER * threads
        self.description = description
        self.runs_per_task = check_runs_per_task(runs_per_task)
        self.tasks_submitted = self.runs_submitted = 0

    def imap_unordered(self, tasks: Iterable[RunTask], total: int | None = None) -> Iterator[tuple[RunTask, dict]]:
        """(task, outcome) for every task, as they finish (:meth:`imap_chunks`, one pair at a time)."""
        for received in self.imap_chunks(tasks, total):
            yield from received

    def imap_chunks(self, tasks: Iterable[RunTask], total: int | None = None) -> Iterator[list[tuple[RunTask, dict]]]:
        """Every task's (task, outcome), a Dask task's worth at a time, as they finish. ``total``: how many
        ``tasks`` holds (None if unknown: then one run per task unless ``runs_per_task`` says otherwise).
        The next tasks are submitted once the consumer has taken a chunk, so a consumer that stores each
        chunk before asking for the next has nothing received and not stored while it waits."""
        from collections import deque  # noqa: PLC0415

        from distributed import as_completed  # noqa: PLC0415

        pending = iter(tasks)
        singles: deque[RunTask] = deque()   # the runs of a chunk Dask gave up on, to be tried one per task
        running: dict[Any, tuple[RunTask, ...]] = {}
        run_times: deque[float] = deque(maxlen=RUN_TIME_SAMPLES)
        self.tasks_submitted = self.runs_submitted = 0
        pulled = 0

        def next_chunk() -> tuple[RunTask, ...]:
            nonlocal pulled
            if singles:
                return (singles.popleft(),)
            size = self.runs_per_task
            if size is None:
                estimate = sorted(run_times)[len(run_times) // 2] if run_times else None
                size = auto_runs_per_task(estimate, None if total is None else total - pulled, self.workers)
            chunk = tuple(itertools.islice(pending, size))
            pulled += len(chunk)
            return chunk

        def fill() -> None:
            while len(running) < self.window:
                chunk = next_chunk()
                if not chunk:
                    return
                # pure=False: two submissions are two runs (the driver merges equal keys itself)
                future = self.client.submit(run_chunk, chunk, self.fn, pure=False)
                running[future] = chunk
                completed.add(future)
                self.tasks_submitted += 1
                self.runs_submitted += len(chunk)

        # with_results: the results are gathered on the client's event loop as the tasks finish, instead of
        # one blocking round trip to a worker per result in this thread (measured: most of the driver's time)
        completed = as_completed(with_results=True, raise_errors=False)
        try:
            fill()
            for future, result in completed:
                chunk = running.pop(future)
                # a run never raises (run_chunk keeps its error); an error here is Dask's own, such as
                # KilledWorker (the task's worker died allowed-failures times running it)
                if future.status != "error":
                    outcomes = result
                elif len(chunk) > 1:     # which of its runs killed the worker? each on its own, to find out
                    singles.extend(chunk)
                    outcomes = []
                else:                    # that run's row
                    outcomes = [_killed_outcome(chunk[0], result[1])]
                future.release()
                if len(outcomes) not in (0, len(chunk)):
                    raise RuntimeError(f"a task of {len(chunk)} runs returned {len(outcomes)} outcomes")
                run_times.extend(o["run_time_s"] for o in outcomes if o["run_time_s"] > 0)
                if outcomes:
                    yield list(zip(chunk, outcomes))
                fill()
        finally:
            for future in running:   # an interrupted study: nothing left running for nobody
                future.cancel()

    def run_many(self, tasks: Iterable[RunTask], on_done: Callable[[int, int], None] | None = None) -> list[dict]:
        """Outcomes in task order (vehicle_dcc.sim.batch.run_serial's contract: design-impedance, spread)."""
        return _in_order(self, tasks, on_done)


def _in_order(executor, tasks: Iterable[RunTask], on_done) -> list[dict]:
    tasks = list(tasks)
    index = {id(t): i for i, t in enumerate(tasks)}
    out: list[dict | None] = [None] * len(tasks)
    for done, (task, outcome) in enumerate(executor.imap_unordered(tasks, total=len(tasks)), start=1):
        out[index[id(task)]] = outcome
        if on_done is not None:
            on_done(done, len(tasks))
    return out


def _check_scheduler(address: str) -> str:
    if not isinstance(address, str) or "://" not in address or not address.split("://", 1)[1]:
        raise ConfigError(f"--scheduler {address!r}: expected an address such as tcp://HOST:8786")
    return address


@contextlib.contextmanager
def open_executor(workers: int | None = None, scheduler: str | None = None, *, window: int | None = None,
                  fn: Callable[[RunTask], dict] = run_task, quiet: bool = True, runs_per_task: int | None = None):
    """An executor for ``workers`` (None: one per core; 0: in this process) or ``scheduler`` (module docstring);
    ``runs_per_task``: a fixed chunk size for a Dask executor (None: chosen as the study runs)."""
    check_runs_per_task(runs_per_task)
    if scheduler is not None and workers is not None:
        raise ConfigError(f"--workers {workers} and --scheduler {scheduler!r}: the cluster at --scheduler has its "
                          "own workers; give one of the two")
    if scheduler is None and workers == 0:
        yield InProcessExecutor(fn)
        return
    if workers is not None and (isinstance(workers, bool) or workers < 0):
        raise ConfigError(f"--workers {workers!r}: a whole number >= 0 (0 = in this process)")
    import logging  # noqa: PLC0415

    from distributed import Client, LocalCluster  # noqa: PLC0415

    if quiet:   # the progress line is the study's report; Dask's own INFO lines would bury it
        for name in ("distributed", "distributed.nanny", "distributed.scheduler", "distributed.worker",
                     "distributed.core", "distributed.http.proxy"):
            logging.getLogger(name).setLevel(logging.ERROR)
    import dask  # noqa: PLC0415

    if scheduler is not None:
        address = _check_scheduler(scheduler)
        # DRIVER_DASK_CONFIG for the client's life: its connection to the scheduler is made (and remade) with it
        with dask.config.set(DRIVER_DASK_CONFIG):
            try:
                client = Client(address, timeout="10s")
            except (OSError, TimeoutError) as err:
                raise ConfigError(f"--scheduler {address!r}: cannot reach a Dask scheduler there ({err})") from err
            try:
                if not client.nthreads():
                    client.wait_for_workers(1, timeout=60)
                yield DaskExecutor(client, window=window, fn=fn, description=f"Dask scheduler {address}",
                                   runs_per_task=runs_per_task)
            finally:
                client.close()
        return
    n = default_workers() if workers is None else int(workers)
    import importlib.util  # noqa: PLC0415

    # The dashboard needs bokeh (pip install bokeh), which is not pinned: the study runs without it. The
    # scheduler's HTTP server starts either way, so it takes any free port (":0"), never a fixed 8787 that
    # another cluster on this host may hold.
    dashboard = importlib.util.find_spec("bokeh") is not None

    # LOCAL_CLUSTER_CONFIG for the cluster's whole life (its nannies hand it to the worker processes)
    with dask.config.set(LOCAL_CLUSTER_CONFIG):
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
                               silence_logs=logging.ERROR if quiet else logging.WARNING)
        try:
            client = Client(cluster)
            try:
                text = f"LocalCluster of {n} worker process(es)"
                if dashboard:
                    text += f", dashboard {client.dashboard_link}"
                yield DaskExecutor(client, window=window, fn=fn, description=text, runs_per_task=runs_per_task)
            finally:
                client.close()
        finally:
            cluster.close()


class _Interrupts:
    """SIGINT as KeyboardInterrupt, except inside :meth:`guarded` sections, where it waits for their end."""

    def __init__(self) -> None:
        self.critical = 0
        self.pending = False
        self._previous = None
        self.installed = False

    def __enter__(self) -> "_Interrupts":
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._handler)
            self.installed = True
        return self

    def __exit__(self, *exc) -> None:
        if self.installed:
            signal.signal(signal.SIGINT, self._previous)

    def _handler(self, signum, frame) -> None:
        if self.critical:
            self.pending = True
        else:
            raise KeyboardInterrupt

    @contextlib.contextmanager
    def guarded(self):
        self.critical += 1
        try:
            yield
        finally:
            self.critical -= 1
            if not self.critical and self.pending:
                self.pending = False
                raise KeyboardInterrupt


class Progress:
    """The study's progress on stderr: one line rewritten in place on a terminal, else one every ``interval_s``."""

    def __init__(self, label: str, total: int, *, stream=None, interval_s: float = 10.0, tty: bool | None = None,
                 clock=time.monotonic) -> None:
        self.label = label
        self.total = total
        self.stream = stream if stream is not None else sys.stderr
        self.tty = self.stream.isatty() if tty is None else tty
        self.interval_s = float(interval_s)
        self.clock = clock
        self.start = clock()
        self.done = self.failed = 0
        self._next = self.start + self.interval_s
        self._last_tty = -math.inf

    def text(self) -> str:
        elapsed = self.clock() - self.start
        finished = self.done + self.failed
        rate = finished / elapsed if elapsed > 0 else 0.0
        left = self.total - finished
        eta = f"ETA {_duration(left / rate)}" if rate > 0 and left > 0 else ("done" if left <= 0 else "ETA -")
        return (f"{self.label}: {finished}/{self.total} runs ({self.done} done, {self.failed} failed), "
                f"{rate:.2f} runs/s, {eta}")

    def update(self, *, failed: bool) -> None:
        if failed:
            self.failed += 1
        else:
            self.done += 1
        now = self.clock()
        if self.tty:
            if now - self._last_tty >= 0.1 or self.done + self.failed == self.total:   # ~10 redraws a second at most
                self._last_tty = now
                self.stream.write(f"\r{self.text()}\x1b[K")
                self.stream.flush()
        elif now >= self._next:
            self._next = now + self.interval_s
            self.stream.write(self.text() + "\n")
            self.stream.flush()

    def close(self) -> None:
        if self.tty:
            self.stream.write(f"\r{self.text()}\x1b[K\n")
        else:
            self.stream.write(self.text() + "\n")
        self.stream.flush()


def _duration(seconds: float) -> str:
    seconds = int(round(seconds))
    if seconds < 60:
        return f"{seconds} s"
    if seconds < 3600:
        return f"{seconds // 60} min {seconds % 60:02d} s"
    return f"{seconds // 3600} h {seconds % 3600 // 60:02d} min"


def pending_tasks(tasks: Iterable[RunTask], to_run: set[str]) -> Iterator[RunTask]:
    """The first task of ``tasks`` with each key in ``to_run`` (an HPS run shared by grid points is run once),
    each key taken out of ``to_run`` as its task is yielded: the set shrinks as the study goes, so the driver
    keeps no record of the runs it has sent (a set of the keys seen would grow by ~0.2 KiB a run)."""
    for task in tasks:
        if task.key in to_run:
            to_run.remove(task.key)
            yield task


def run_study(spec, out, executor, *, batch_rows: int = 100, flush_s: float = 10.0,
              progress: Progress | None = None, on_row: Callable[[dict], None] | None = None) -> dict[str, Any]:
    """Run ``spec`` (a :class:`vehicle_dcc.study.spec.StudySpec`) on ``executor`` into the table ``out``.

    Returns the counts: ``total`` (runs after merging equal keys), ``skipped`` (already in the table),
    ``done``, ``failed``, ``rows`` (the table's rows at the end). On Ctrl-C the received rows are written
    and folded into the table, then KeyboardInterrupt propagates with ``args[0]`` holding the counts.
    """
    from .table import TableWriter, done_keys, flatten_outcome  # noqa: PLC0415

    counts = {"total": 0, "skipped": 0, "merged": 0, "done": 0, "failed": 0, "rows": 0}
    with TableWriter(out, batch_rows=batch_rows, flush_s=flush_s) as writer, _Interrupts() as interrupts:
        with interrupts.guarded():
            ok, _failed_before = done_keys(out)
            # the spec's tasks are generated twice: the first time only for their keys (the second feeds the
            # executor); what is left to run is a set of keys that empties as the runs are sent
            keys = [t.key for t in spec.tasks()]
            unique = set(keys)
            to_run = unique - ok
            counts.update(total=len(unique), skipped=len(unique) - len(to_run), merged=len(keys) - len(unique))
            del keys, unique, ok, _failed_before
        total = len(to_run)
        if progress is not None:
            progress.total = total
        try:
            for received in executor.imap_chunks(pending_tasks(spec.tasks(), to_run), total=total):
                with interrupts.guarded():   # a chunk's rows are stored together: a Ctrl-C waits for them
                    for task, outcome in received:
                        row = flatten_outcome(task.labels, outcome)
                        failed = outcome["error"] is not None
                        writer.add(row)
                        counts["failed" if failed else "done"] += 1
                        if progress is not None:
                            progress.update(failed=failed)
                        if on_row is not None:
                            on_row(row)
        except KeyboardInterrupt:
            with interrupts.guarded():
                counts["rows"] = writer.compact()
            raise KeyboardInterrupt(counts) from None
        with interrupts.guarded():
            counts["rows"] = writer.compact()
    return counts


__all__ = ["DRIVER_DASK_CONFIG", "DaskExecutor", "InProcessExecutor", "LOCAL_CLUSTER_CONFIG", "Progress",
           "auto_runs_per_task", "check_runs_per_task", "default_workers", "open_executor", "pending_tasks", "run_study"]
