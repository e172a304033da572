"""The results table of a study: one Parquet file, filled in batches that survive any interrupt.

Layout, for ``--out RESULTS.parquet``:

- ``RESULTS.parquet``: the table, a single Parquet file, one row per run, no two rows with one key;
- ``RESULTS.parquet.parts/``: while a study runs, every batch of finished rows as its own Parquet
  file ``part-NNNNNN.parquet``; folded into the table at the end (and on Ctrl-C), then removed.

Why this keeps the table valid at every moment an interrupt can hit:

- every file is written under a temporary name, flushed to disk (fsync) and only then renamed into
  place (``os.replace``, atomic on POSIX): a reader sees the old file or the new one, never half of one;
- a batch is on disk once its part file is renamed; a kill before that loses that batch only
  (at most ``batch_rows`` rows, or ``flush_s`` seconds' worth), and the next run redoes those runs;
- compaction writes the new table (old table + parts, one row per key) as a temporary file, renames it
  over the old one, and only then deletes the parts it folded in. A kill between the rename and the
  deletions leaves rows both in the table and in a part: :func:`read_results` (what resuming and
  ``study report`` read) keeps one row per key, and the next compaction drops the copy. The table file
  itself never holds a duplicate;
- one study at a time writes a table (an exclusive ``flock`` on ``RESULTS.parquet.parts/.lock``).

Which row wins for a key: the last one written (parts in order after the table), so a failed run that
succeeds on a rerun replaces its error row.

Columns are flat (:func:`flatten_outcome`): ``key``, the labels of the task (``controller``,
``scenario``, ``family``, ``param.<dotted name>`` ...), ``error``, ``metric.<name>`` and, for the
per-corner metrics, ``metric.<name>.<corner>``. Batches may differ in columns (an error row has no
metrics); they are unified when read, a missing column read as null.
"""
from __future__ import annotations

import contextlib
import fcntl
import math
import os
from pathlib import Path
from typing import Any, Iterable, Iterator, Mapping

from ..errors import ConfigError

KEY = "key"
TMP_PREFIX = ".tmp-"   # pyarrow's dataset discovery skips names starting with "." too


def parts_dir(out: Path) -> Path:
    return out.with_name(out.name + ".parts")


def lock_path(out: Path) -> Path:
    return parts_dir(out) / ".lock"


def flatten_outcome(labels: Mapping[str, Any], outcome: Mapping[str, Any]) -> dict[str, Any]:
    """One table row from a task's labels and :func:`vehicle_dcc.sim.batch.run_task`'s outcome."""
    row: dict[str, Any] = {KEY: outcome["key"], **labels, "error": outcome["error"],
                           "error_traceback": outcome.get("traceback"),
                           "steps": int(outcome.get("steps") or 0), "sim_time_s": float(outcome.get("sim_time_s") or 0.0),
                           "wall_time_s": float(outcome.get("wall_time_s") or 0.0),
                           "run_time_s": float(outcome.get("run_time_s") or 0.0),
                           "run_cpu_s": float(outcome.get("run_cpu_s") or 0.0)}
    for name, value in (outcome.get("metrics") or {}).items():
        if isinstance(value, Mapping):
            for corner, v in value.items():
                row[f"metric.{name}.{corner}"] = v
        else:
            row[f"metric.{name}"] = value
    for name, value in (outcome.get("summary") or {}).items():
        row[f"summary.{name}"] = value
    return row


def _type_of(values: list[Any]):
    import pyarrow as pa  # noqa: PLC0415

    kinds = {type(v) for v in values if v is not None}
    if not kinds:
        return pa.null()
    if kinds <= {bool}:
        return pa.bool_()
    if kinds <= {int}:
        return pa.int64()
    if kinds <= {int, float}:
        return pa.float64()
    return pa.string()


def rows_to_table(rows: list[Mapping[str, Any]]):
    """A pyarrow Table of ``rows``: columns in first-seen order, each typed from its values."""
    import pyarrow as pa  # noqa: PLC0415

    names: dict[str, None] = {}
    for row in rows:
        names.update(dict.fromkeys(row))
    arrays, fields = [], []
    for name in names:
        values = [row.get(name) for row in rows]
        kind = _type_of(values)
        if kind == pa.string():
            values = [None if v is None else str(v) for v in values]
        elif kind == pa.float64():
            values = [None if v is None else float(v) for v in values]
        arrays.append(pa.array(values, type=kind))
        fields.append(pa.field(name, kind))
    return pa.Table.from_arrays(arrays, schema=pa.schema(fields))


def _fsync_dir(directory: Path) -> None:
    fd = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _write_atomically(table, target: Path) -> None:
    import pyarrow.parquet as pq  # noqa: PLC0415

    tmp = target.with_name(f"{TMP_PREFIX}{target.name}.{os.getpid()}")
    pq.write_table(table, tmp)
    with open(tmp, "rb") as f:
        os.fsync(f.fileno())
    os.replace(tmp, target)
    _fsync_dir(target.parent)


def _part_files(out: Path) -> list[Path]:
    directory = parts_dir(out)
    if not directory.is_dir():
        return []
    return sorted(p for p in directory.iterdir() if p.name.startswith("part-") and p.suffix == ".parquet")


def _sources(out: Path) -> list[Path]:
    return ([out] if out.is_file() else []) + _part_files(out)


def _read(path: Path):
    import pyarrow.parquet as pq  # noqa: PLC0415

    try:   # ParquetFile, not read_table: one file needs no pyarrow.dataset (~0.1-0.3 s of CPU to import)
        return pq.ParquetFile(path).read()
    except (OSError, ValueError) as err:  # pyarrow's ArrowInvalid is a ValueError
        raise ConfigError(f"{path}: not a readable Parquet table ({err})") from err


def _conform(schema, table):
    """``table`` with ``schema``'s columns in its order, a column it lacks as nulls."""
    import pyarrow as pa  # noqa: PLC0415

    columns = [table.column(f.name).cast(f.type) if f.name in table.column_names else pa.nulls(table.num_rows, f.type)
               for f in schema]
    return pa.Table.from_arrays(columns, schema=schema)


def _unify(tables: list) -> list:
    import pyarrow as pa  # noqa: PLC0415

    schema = pa.unify_schemas([t.schema for t in tables], promote_options="permissive")
    return [_conform(schema, t) for t in tables]


def _winners(tables: list) -> list[list[int]]:
    """Per table, the row indices that hold the last row written for their key (module docstring)."""
    last: dict[str, tuple[int, int]] = {}
    for t_index, table in enumerate(tables):
        for r_index, key in enumerate(table.column(KEY).to_pylist()):
            last[key] = (t_index, r_index)
    keep: list[list[int]] = [[] for _ in tables]
    for t_index, r_index in last.values():
        keep[t_index].append(r_index)
    return [sorted(k) for k in keep]


def read_results(out: str | Path):
    """Every row the study at ``out`` holds (the table and any parts left), one per key; None if none."""
    import pyarrow as pa  # noqa: PLC0415

    out = Path(out)
    sources = _sources(out)
    if not sources:
        return None
    tables = [_read(p) for p in sources]
    for path, table in zip(sources, tables):
        if KEY not in table.column_names:
            raise ConfigError(f"{path}: not a study table (no {KEY!r} column)")
    tables = _unify(tables)
    keep = _winners(tables)
    return pa.concat_tables([t.take(pa.array(k, type=pa.int64())) for t, k in zip(tables, keep)])


def done_keys(out: str | Path) -> tuple[set[str], set[str]]:
    """(keys with a successful row, keys whose last row is an error) of the study at ``out``."""
    table = read_results(out)
    if table is None:
        return set(), set()
    keys = table.column(KEY).to_pylist()
    errors = table.column("error").to_pylist() if "error" in table.column_names else [None] * len(keys)
    ok = {k for k, e in zip(keys, errors) if e is None}
    return ok, set(keys) - ok


class TableWriter:
    """Appends rows to the study table at ``out`` in batches (module docstring). One per study run.

    Use as a context manager: entering takes the lock (a second study on the same table is refused
    with a ConfigError naming it), :meth:`add` buffers a row and writes a part file once
    ``batch_rows`` rows are buffered or ``flush_s`` seconds have passed since the last write,
    :meth:`flush` writes what is buffered, :meth:`compact` folds the parts into the table.
    """

    def __init__(self, out: str | Path, *, batch_rows: int = 100, flush_s: float = 10.0, clock=None) -> None:
        import time  # noqa: PLC0415

        self.out = Path(out)
        self.batch_rows = max(1, int(batch_rows))
        self.flush_s = float(flush_s)
        self._clock = clock or time.monotonic
        self._rows: list[dict[str, Any]] = []
        self._last_flush = self._clock()
        self._lock_fd: int | None = None
        self._seq = 0
        self.rows_written = 0

    def __enter__(self) -> "TableWriter":
        directory = parts_dir(self.out)
        directory.mkdir(parents=True, exist_ok=True)
        fd = os.open(lock_path(self.out), os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise ConfigError(f"--out {str(self.out)!r}: another study is writing this table (it holds "
                              f"{lock_path(self.out)}); wait for it or choose another --out") from None
        self._lock_fd = fd
        for stale in directory.iterdir():   # a killed writer's half-written file: never renamed, never read
            if stale.name.startswith(TMP_PREFIX):
                stale.unlink()
        for stale in self.out.parent.glob(f"{TMP_PREFIX}{self.out.name}.*"):
            stale.unlink()
        existing = _part_files(self.out)
        self._seq = max((int(p.stem.split("-")[1]) for p in existing), default=0)
        return self

    def __exit__(self, *exc) -> None:
        if self._lock_fd is not None:
            directory = parts_dir(self.out)
            if not _part_files(self.out):   # all folded in: nothing left beside the table but the lock
                lock_path(self.out).unlink(missing_ok=True)
                with contextlib.suppress(OSError):
                    directory.rmdir()
            fcntl.flock(self._lock_fd, fcntl.LOCK_UN)
            os.close(self._lock_fd)
            self._lock_fd = None

    @property
    def buffered(self) -> int:
        return len(self._rows)

    def add(self, row: dict[str, Any]) -> bool:
        """Buffer ``row``; True if this call wrote a part file."""
        self._rows.append(row)
        if len(self._rows) >= self.batch_rows or self._clock() - self._last_flush >= self.flush_s:
            self.flush()
            return True
        return False

    def flush(self) -> None:
        self._last_flush = self._clock()
        if not self._rows:
            return
        self._seq += 1
        _write_atomically(rows_to_table(self._rows), parts_dir(self.out) / f"part-{self._seq:06d}.parquet")
        self.rows_written += len(self._rows)
        self._rows = []

    def compact(self) -> int:
        """Fold the parts into the table (one row per key, the last written); the table's row count."""
        import pyarrow as pa  # noqa: PLC0415
        import pyarrow.parquet as pq  # noqa: PLC0415

        self.flush()
        parts = _part_files(self.out)
        sources = _sources(self.out)
        if not parts:
            return pq.ParquetFile(self.out).metadata.num_rows if self.out.is_file() else 0
        # Streamed into the new file one row group at a time: the driver holds the key columns and one
        # row group in memory, whatever the table's size.
        schemas = [pq.read_schema(p) for p in sources]
        schema = pa.unify_schemas(schemas, promote_options="permissive")
        keys = [pq.ParquetFile(p).read(columns=[KEY]) for p in sources]
        keep = _winners(keys)
        del keys
        tmp = self.out.with_name(f"{TMP_PREFIX}{self.out.name}.{os.getpid()}")
        total = 0
        with pq.ParquetWriter(tmp, schema) as writer:
            for path, rows in zip(sources, keep):
                wanted = set(rows)
                offset = 0
                source = pq.ParquetFile(path)
                for group in range(source.num_row_groups):   # row group by row group: flat memory
                    table = source.read_row_group(group)
                    take = [i - offset for i in range(offset, offset + table.num_rows) if i in wanted]
                    offset += table.num_rows
                    if take:
                        writer.write_table(_conform(schema, table).take(pa.array(take, type=pa.int64())))
                        total += len(take)
        with open(tmp, "rb") as f:
            os.fsync(f.fileno())
        os.replace(tmp, self.out)
        _fsync_dir(self.out.parent)
        for part in parts:   # after the rename: a kill here leaves copies that read_results skips
            part.unlink()
        return total


def finite(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def iter_rows(table, columns: Iterable[str] | None = None) -> Iterator[dict[str, Any]]:
    """The rows of a pyarrow table as dicts (``columns`` only, if given)."""
    names = list(columns) if columns is not None else table.column_names
    data = {name: table.column(name).to_pylist() for name in names if name in table.column_names}
    for i in range(table.num_rows):
        yield {name: values[i] for name, values in data.items()}


__all__ = ["KEY", "TableWriter", "done_keys", "flatten_outcome", "iter_rows", "lock_path", "parts_dir",
           "read_results", "rows_to_table"]
