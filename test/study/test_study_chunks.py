"""How the study engine groups runs into Dask tasks (chunks), without a cluster: the automatic size, the
worker-side loop that keeps one outcome per run, and the --runs-per-task flag (test_study_cluster.py runs
chunks on a real LocalCluster)."""
from __future__ import annotations

import pytest

from vehicle_dcc import cli
from vehicle_dcc.sim.batch import RunTask, run_chunk
from vehicle_dcc.study import runner
from vehicle_dcc.study.runner import MAX_RUNS_PER_TASK, auto_runs_per_task


@pytest.mark.parametrize("run_time_s, remaining, workers, size", [
    (None, 10_000, 2, 1),        # nothing came back yet: one run per task
    (0.05, None, 2, 1),          # how many are left is unknown: one run per task
    (0.05, 12, 2, 1),            # a small study: 12 runs are too few for 4 tasks per worker of 2 runs
    (0.05, 16, 2, 2),            # ... 16 are just enough
    (0.05, 10_000, 2, 20),       # 20 runs of 50 ms: 1 s of work
    (0.05, 80, 2, 10),           # what is left, shared as 4 tasks per worker
    (0.05, 80, 4, 5),
    (0.001, 10_000, 2, MAX_RUNS_PER_TASK),   # very short runs: capped
    (0.0, 10_000, 2, MAX_RUNS_PER_TASK),
    (3.0, 10_000, 2, 1),         # runs longer than a task's target: one each
    (0.05, 0, 2, 1),
])
def test_the_automatic_chunk_is_a_second_of_work_but_leaves_every_worker_several_tasks(run_time_s, remaining,
                                                                                        workers, size):
    assert auto_runs_per_task(run_time_s, remaining, workers) == size


def _task(key: str) -> RunTask:
    return RunTask("hps", {}, None, key)


def test_a_chunk_keeps_one_outcome_per_run_in_order_when_one_raises():
    def fn(task):
        if task.key == "b":
            raise ValueError("bad run\nsecond line")
        return {"key": task.key, "error": None, "metrics": {"x": 1.0}}

    outcomes = run_chunk([_task("a"), _task("b"), _task("c")], fn)
    assert [o["key"] for o in outcomes] == ["a", "b", "c"]
    assert outcomes[0]["metrics"] == {"x": 1.0} and outcomes[2]["metrics"] == {"x": 1.0}
    assert outcomes[1]["error"] == "ValueError: bad run" and "second line" in outcomes[1]["traceback"]
    assert outcomes[1]["metrics"] == {} and outcomes[1]["run_time_s"] == 0.0


SPEC = """
controllers: [hps]
scenarios:
  - obstacle: {types: [bump], heights_m: [0.05], lengths_m: [1.0], speeds_km_h: [20], duration_s: 1}
"""


class _Stop(Exception):
    pass


@pytest.fixture()
def opened(monkeypatch):
    """The keyword arguments the command opens its executor with (then it stops, nothing runs)."""
    seen: list[dict] = []

    def capture(*args, **kwargs):
        seen.append(kwargs)
        raise _Stop()
    monkeypatch.setattr(runner, "open_executor", capture)
    return seen


@pytest.mark.parametrize("value", ["0", "-2"])
def test_a_bad_runs_per_task_is_one_error_line_naming_it(tmp_path, capsys, opened, value):
    spec = tmp_path / "s.yaml"
    spec.write_text(SPEC)
    assert cli.main(["study", str(spec), "--out", str(tmp_path / "r.parquet"), "--runs-per-task", value]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"--runs-per-task {value}: a whole number >= 1" in err[0], err
    assert not opened
    with pytest.raises(SystemExit):     # not a number: argparse's own line names the flag
        cli.main(["study", str(spec), "--out", str(tmp_path / "r.parquet"), "--runs-per-task", "x"])
    assert "argument --runs-per-task: invalid int value: 'x'" in capsys.readouterr().err


def test_runs_per_task_reaches_the_executor_and_is_left_to_the_engine_without_it(tmp_path, opened):
    spec = tmp_path / "s.yaml"
    spec.write_text(SPEC)
    for extra, expected in ((["--runs-per-task", "7"], 7), ([], None)):
        with pytest.raises(_Stop):
            cli.main(["study", str(spec), "--out", str(tmp_path / "r.parquet"), "--workers", "2", *extra])
        assert opened[-1]["runs_per_task"] == expected
