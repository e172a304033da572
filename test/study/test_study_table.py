"""The study table: batches that stay valid whatever moment an interrupt hits, one row per key."""
from __future__ import annotations

import os
import shutil
import signal

import pyarrow.parquet as pq
import pytest

from vehicle_dcc.errors import ConfigError
from vehicle_dcc.study.runner import _Interrupts
from vehicle_dcc.study.table import TableWriter, done_keys, flatten_outcome, parts_dir, read_results


def _outcome(key, error=None, value=1.0):
    metrics = {} if error else {"body_accel_rms": value, "stroke_rms_m": {"l1": 0.01, "r1": 0.02}, "fallback_steps": 0}
    return {"key": key, "error": error, "traceback": "Traceback ..." if error else None, "metrics": metrics,
            "summary": {}, "steps": 0 if error else 10, "sim_time_s": 0.04, "wall_time_s": 0.001, "run_time_s": 0.01}


def _row(key, error=None, value=1.0, **labels):
    return flatten_outcome({"controller": "dcc", **labels}, _outcome(key, error, value))


def test_rows_are_flat_and_batches_with_other_columns_unify(tmp_path):
    out = tmp_path / "t.parquet"
    with TableWriter(out, batch_rows=2) as writer:
        writer.add(_row("a", error="ConfigError: dcc.damping = 0.0: must be > 0"))
        writer.add(_row("b", **{"param.dcc.stiffness": 3000.0}))   # a full batch: written
        assert len(list(parts_dir(out).glob("part-*.parquet"))) == 1
        writer.add(_row("c", value=2.0))
        assert writer.compact() == 3
    table = pq.read_table(out)
    rows = {r["key"]: r for r in table.to_pylist()}
    assert rows["a"]["error"].startswith("ConfigError") and rows["a"]["metric.body_accel_rms"] is None
    assert rows["b"]["metric.stroke_rms_m.r1"] == 0.02 and rows["b"]["param.dcc.stiffness"] == 3000.0
    assert rows["c"]["param.dcc.stiffness"] is None and rows["c"]["metric.fallback_steps"] == 0
    assert not parts_dir(out).exists()   # folded in, and the lock with it


def test_the_last_row_written_for_a_key_wins_so_a_retried_failure_replaces_its_error(tmp_path):
    out = tmp_path / "t.parquet"
    with TableWriter(out) as writer:
        writer.add(_row("a", error="RuntimeError: boom"))
        writer.add(_row("b"))
        writer.compact()
    assert done_keys(out) == ({"b"}, {"a"})
    with TableWriter(out) as writer:
        writer.add(_row("a", value=5.0))
        writer.compact()
    rows = {r["key"]: r for r in pq.read_table(out).to_pylist()}
    assert len(rows) == 2 and rows["a"]["error"] is None and rows["a"]["metric.body_accel_rms"] == 5.0
    assert done_keys(out) == ({"a", "b"}, set())


def test_a_kill_between_compaction_and_cleanup_leaves_no_duplicate_in_what_is_read(tmp_path):
    out = tmp_path / "t.parquet"
    with TableWriter(out, batch_rows=1) as writer:
        writer.add(_row("a"))
        writer.add(_row("b"))
        kept = tmp_path / "saved"
        shutil.copytree(parts_dir(out), kept)
        writer.compact()
    # as if killed after the table was renamed into place but before the parts were deleted
    shutil.copytree(kept, parts_dir(out))
    (parts_dir(out) / ".lock").unlink(missing_ok=True)
    assert pq.read_table(out).num_rows == 2          # the file itself never holds a copy
    assert sorted(read_results(out).column("key").to_pylist()) == ["a", "b"]
    with TableWriter(out) as writer:                 # the next study folds the copies away
        assert writer.compact() == 2
    assert sorted(pq.read_table(out).column("key").to_pylist()) == ["a", "b"]


def test_a_half_written_batch_is_never_read_and_is_cleared_by_the_next_writer(tmp_path):
    out = tmp_path / "t.parquet"
    with TableWriter(out, batch_rows=1) as writer:
        writer.add(_row("a"))
    torn = parts_dir(out) / ".tmp-part-000002.parquet.999"
    torn.write_bytes(b"PAR1 cut short")       # a write killed before its rename
    assert read_results(out).column("key").to_pylist() == ["a"]
    with TableWriter(out) as writer:
        assert not torn.exists()
        writer.add(_row("b"))
        assert writer.compact() == 2


def test_a_second_study_on_the_same_table_is_refused_in_one_line(tmp_path):
    out = tmp_path / "t.parquet"
    with TableWriter(out):
        with pytest.raises(ConfigError, match="another study is writing this table") as err:
            TableWriter(out).__enter__()
    assert "\n" not in str(err.value)


def test_a_sigint_during_a_batch_write_waits_for_the_write(tmp_path):
    out = tmp_path / "t.parquet"
    with TableWriter(out, batch_rows=1) as writer, _Interrupts() as interrupts:
        assert interrupts.installed
        with pytest.raises(KeyboardInterrupt):
            with interrupts.guarded():
                os.kill(os.getpid(), signal.SIGINT)   # delivered here, in the middle of the section
                writer.add(_row("a"))                  # ... which still completes its write
                assert interrupts.pending
        assert len(list(parts_dir(out).glob("part-*.parquet"))) == 1
        with pytest.raises(KeyboardInterrupt):        # outside a section it stops at once
            os.kill(os.getpid(), signal.SIGINT)
            for _ in range(1000):
                pass
    assert read_results(out).column("key").to_pylist() == ["a"]


def test_compaction_keeps_the_right_rows_across_row_groups(tmp_path):
    out = tmp_path / "t.parquet"
    with TableWriter(out, batch_rows=3) as writer:
        for i in range(7):
            writer.add(_row(f"k{i}", value=float(i)))
        writer.compact()
    with TableWriter(out, batch_rows=2) as writer:
        for i in (1, 5, 8):                       # two keys rewritten, one new
            writer.add(_row(f"k{i}", value=100.0 + i))
        writer.compact()
    file = pq.ParquetFile(out)
    assert file.metadata.num_row_groups > 1
    values = {r["key"]: r["metric.body_accel_rms"] for r in file.read().to_pylist()}
    assert values == {**{f"k{i}": float(i) for i in range(7)}, "k1": 101.0, "k5": 105.0, "k8": 108.0}
