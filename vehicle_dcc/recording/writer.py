"""Writing a bag: :class:`BagWriter` (MCAP files in the rosbag2 layout) and its ``metadata.yaml``.
"""
from __future__ import annotations

import math
import os
import struct
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from .. import __version__
from ..errors import BagError
from .definitions import (MESSAGE_ENCODING, PROFILE, SCHEMA_ENCODING, QosProfile, canonical_type_name,
                          message_definition_text, qos_profiles_yaml, type_description_hash)
from .files import (FILE_INDEX, METADATA_FILE, ROSBAG2_METADATA_NAME, ROSBAG2_METADATA_VERSION, RUN_METADATA_NAME,
                    TopicSelection, bag_files)


class _WriteThrough:
    """A file the MCAP writer writes into with no user-space buffer, so each finished chunk reaches
    the operating system at once and survives a SIGKILL of the recorder."""

    def __init__(self, path: Path) -> None:
        # "xb": never overwrite an existing file.
        self._file = open(path, "xb", buffering=0)  # noqa: SIM115 - closed in close()

    def write(self, data: bytes) -> int:
        view = memoryview(data)
        while view:
            n = self._file.write(view)
            view = view[n:]
        return len(data)

    def tell(self) -> int:
        return self._file.tell()

    def flush(self) -> None:
        pass

    def close(self) -> None:
        self._file.close()


def _next_file(directory: Path) -> Path:
    used = [int(m.group("index")) for p in directory.iterdir() if (m := FILE_INDEX.match(p.name))]
    return directory / f"{directory.name}_{max(used, default=-1) + 1}.mcap"


class BagWriter:
    """Writes serialized ROS 2 messages into a bag (see the module docstring for the layout).

    ``path`` is a bag directory (created if missing; an existing one gets the next ``<name>_<i>.mcap``)
    or a path ending in ``.mcap`` for a single file (which must not exist yet).
    Use as a context manager, or call :meth:`close`; close also runs from atexit as a last resort.

    ``max_file_bytes`` / ``max_file_duration_s`` split a directory bag as ``ros2 bag record
    --max-bag-size / --max-bag-duration`` do: when the open file reaches either (0: no limit) it is
    finished and the next ``<name>_<i+1>.mcap`` continues with the same topics. Besides smaller
    files this bounds the writer's memory: the MCAP writer keeps an index entry per chunk until the
    file is finished (a few kB each, tens of MB per hour at full rate).
    """

    def __init__(self, path: Path | str, *, run_metadata: Mapping[str, str] | None = None,
                 compression: str = "zstd", chunk_size_bytes: int = 512 * 1024,
                 flush_interval_s: float = 1.0, selection: TopicSelection | None = None,
                 max_file_bytes: int = 0, max_file_duration_s: float = 0.0) -> None:
        compressions = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}
        if compression not in compressions:
            raise BagError(f"compression {compression!r} unknown (known: {', '.join(compressions)})")
        if chunk_size_bytes < 1024:
            raise BagError(f"chunk_size_bytes = {chunk_size_bytes}: must be >= 1024")
        if not flush_interval_s > 0:
            raise BagError(f"flush_interval_s = {flush_interval_s}: must be > 0")
        if isinstance(max_file_bytes, bool) or not isinstance(max_file_bytes, int) or max_file_bytes < 0:
            raise BagError(f"max_file_bytes = {max_file_bytes!r}: must be a whole number of bytes >= 0 (0: no limit)")
        if not (isinstance(max_file_duration_s, (int, float)) and math.isfinite(max_file_duration_s)
                and max_file_duration_s >= 0):
            raise BagError(f"max_file_duration_s = {max_file_duration_s!r}: must be a finite number of seconds "
                           ">= 0 (0: no limit)")
        path = Path(path)
        if path.suffix == ".mcap" and (max_file_bytes or max_file_duration_s):
            raise BagError(f"{path}: a single-file bag cannot be split; record into a directory to use "
                           "max_file_bytes / max_file_duration_s")
        if path.suffix == ".mcap":
            self.directory: Path | None = None
            self.file_path = path
            path.parent.mkdir(parents=True, exist_ok=True)
        else:
            if path.exists() and not path.is_dir():
                raise BagError(f"cannot record into {path}: it exists and is not a bag directory")
            path.mkdir(parents=True, exist_ok=True)
            self.directory = path
            self.file_path = _next_file(path)
        self.compression = compression
        self._compression_type = compressions[compression]
        self._chunk_size_bytes = chunk_size_bytes
        self.selection = selection or TopicSelection()
        self._flush_interval_ns = int(flush_interval_s * 1e9)
        self._max_file_bytes = max_file_bytes
        self._max_file_duration_ns = int(max_file_duration_s * 1e9)
        self.topics: dict[str, tuple[str, tuple[QosProfile, ...]]] = {}
        self.counts: dict[str, int] = {}           # messages per topic in the open file
        self._earlier_files_messages = 0           # messages in the files this writer already finished
        self.files: list[Path] = []                # every file this writer created, in order
        self.run_metadata = dict(run_metadata or {})
        self._start_file()
        self._closed = False
        import atexit  # noqa: PLC0415

        atexit.register(self.close)

    def _start_file(self) -> None:
        """Open ``self.file_path`` and declare in it every topic declared so far."""
        try:
            self._stream = _WriteThrough(self.file_path)
        except FileExistsError as err:
            raise BagError(f"{self.file_path} already exists; a recording never overwrites one") from err
        except OSError as err:
            raise BagError(f"cannot create {self.file_path}: {err.strerror}") from err
        self.files.append(self.file_path)
        self._writer = Writer(self._stream, chunk_size=self._chunk_size_bytes, compression=self._compression_type)
        self._writer.start(profile=PROFILE, library=f"vehicle_dcc/{__version__} (mcap-python)")
        self._last_flush_ns = time.monotonic_ns()
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._first_log_ns: int | None = None
        self._last_log_ns: int | None = None
        if self.run_metadata:
            # Written first, outside any chunk, so even a killed recording keeps its run description.
            self._writer.add_metadata(RUN_METADATA_NAME, self.run_metadata)
        declared, self.topics = self.topics, {}
        for topic, (type_name, offered_qos) in declared.items():
            self._declare(topic, type_name, offered_qos)

    def _finish_file(self) -> None:
        try:
            info = self._file_info()
            self._writer.add_metadata(ROSBAG2_METADATA_NAME, {
                "serialized_metadata": yaml.safe_dump(
                    _bag_metadata([info], self.run_metadata), sort_keys=False)})
            self._writer.finish()
        finally:
            self._stream.close()

    def _roll_over(self) -> None:
        """Finish the open file and continue in the bag's next one (a split, not a restart)."""
        self._finish_file()
        self._earlier_files_messages += sum(self.counts.values())
        self.file_path = _next_file(self.directory)
        self._start_file()
        write_metadata_yaml(self.directory)

    def _file_is_full(self) -> bool:
        if self._max_file_bytes and self._stream.tell() >= self._max_file_bytes:
            return True
        return bool(self._max_file_duration_ns and self._first_log_ns is not None
                    and self._last_log_ns - self._first_log_ns >= self._max_file_duration_ns)

    # The context manager closes on every exit path, exceptions and KeyboardInterrupt included.
    def __enter__(self) -> "BagWriter":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def add_topic(self, topic: str, type_name: str, *, offered_qos: Sequence[QosProfile] = (QosProfile(),)) -> bool:
        """Declare a topic before writing to it; False (and nothing declared) if the selection excludes it."""
        self._check_open()
        if not self.selection.selects(topic):
            return False
        type_name = canonical_type_name(type_name)
        if topic in self.topics:
            if self.topics[topic][0] != type_name:
                raise BagError(f"topic {topic} already recorded as {self.topics[topic][0]}, not {type_name}")
            return True
        self._declare(topic, type_name, tuple(offered_qos))
        return True

    def _declare(self, topic: str, type_name: str, offered_qos: tuple[QosProfile, ...]) -> None:
        if type_name not in self._schemas:
            self._schemas[type_name] = self._writer.register_schema(
                name=type_name, encoding=SCHEMA_ENCODING, data=message_definition_text(type_name).encode())
        self._channels[topic] = self._writer.register_channel(
            topic=topic, message_encoding=MESSAGE_ENCODING, schema_id=self._schemas[type_name],
            metadata={"offered_qos_profiles": qos_profiles_yaml(offered_qos),
                      "topic_type_hash": type_description_hash(type_name)})
        self.topics[topic] = (type_name, offered_qos)
        self.counts[topic] = 0

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None = None,
              sequence: int = 0) -> None:
        """Store one serialized message as is. ``log_time_ns`` is the receive time (rosbag2's recv_timestamp)."""
        try:
            channel = self._channels[topic]
        except KeyError:
            self._check_open()
            raise BagError(f"topic {topic} was not declared with add_topic() (declared: "
                           f"{', '.join(sorted(self._channels)) or 'none'})") from None
        self._writer.add_message(channel_id=channel, log_time=log_time_ns, data=bytes(data),
                                 publish_time=log_time_ns if publish_time_ns is None else publish_time_ns,
                                 sequence=sequence & 0xFFFFFFFF)
        self.counts[topic] += 1
        if self._first_log_ns is None:
            self._first_log_ns = log_time_ns
        self._first_log_ns = min(self._first_log_ns, log_time_ns)
        self._last_log_ns = log_time_ns if self._last_log_ns is None else max(self._last_log_ns, log_time_ns)
        if (self._max_file_bytes or self._max_file_duration_ns) and self._file_is_full():
            self._roll_over()
            return
        now = time.monotonic_ns()
        if now - self._last_flush_ns >= self._flush_interval_ns:
            self.flush()

    def flush(self) -> None:
        """Finish the open chunk and hand it to the operating system (what a hard kill can then not lose)."""
        self._check_open()
        self._writer.flush()
        self._last_flush_ns = time.monotonic_ns()

    @property
    def message_count(self) -> int:
        """Messages written into every file of this writer."""
        return self._earlier_files_messages + sum(self.counts.values())

    @property
    def closed(self) -> bool:
        return self._closed

    def close(self) -> None:
        """Finish the file (summary, indexes, rosbag2 metadata record) and write metadata.yaml. Idempotent."""
        if self._closed:
            return
        self._closed = True
        import atexit  # noqa: PLC0415

        atexit.unregister(self.close)
        self._finish_file()
        if self.directory is not None:
            write_metadata_yaml(self.directory)

    def _file_info(self) -> "_FileInfo":
        return _FileInfo(
            name=self.file_path.name, start_ns=self._first_log_ns or 0,
            end_ns=self._last_log_ns or 0,
            topics={t: (ty, qos_profiles_yaml(q), type_description_hash(ty), self.counts[t])
                    for t, (ty, q) in self.topics.items()})

    def _check_open(self) -> None:
        if self._closed:
            raise BagError(f"bag file {self.file_path} is already closed")




@dataclass
class _FileInfo:
    name: str
    start_ns: int
    end_ns: int
    topics: dict[str, tuple[str, str, str, int]]  # topic -> (type, qos yaml, type hash, count)

    @property
    def message_count(self) -> int:
        return sum(c for *_, c in self.topics.values())


def _bag_metadata(files: Sequence[_FileInfo], custom: Mapping[str, str]) -> dict[str, Any]:
    """rosbag2's BagMetadata (version 9) for some files of one bag."""
    with_messages = [f for f in files if f.message_count]
    start = min((f.start_ns for f in with_messages), default=0)
    end = max((f.end_ns for f in with_messages), default=0)
    topics: dict[str, list[Any]] = {}
    for f in files:
        for topic, (type_name, qos, type_hash, count) in f.topics.items():
            entry = topics.setdefault(topic, [type_name, qos, type_hash, 0])
            entry[3] += count
    return {
        "version": ROSBAG2_METADATA_VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": max(0, end - start)},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": sum(f.message_count for f in files),
        "topics_with_message_count": [
            {"topic_metadata": {"name": topic, "type": type_name, "serialization_format": MESSAGE_ENCODING,
                                "offered_qos_profiles": yaml.safe_load(qos) or [],
                                "type_description_hash": type_hash},
             "message_count": count}
            for topic, (type_name, qos, type_hash, count) in topics.items()],
        # Chunk compression inside MCAP is storage-level: rosbag2 then reports no bag compression.
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [f.name for f in files],
        "files": [{"path": f.name, "starting_time": {"nanoseconds_since_epoch": f.start_ns},
                   "duration": {"nanoseconds": max(0, f.end_ns - f.start_ns)},
                   "message_count": f.message_count} for f in files],
        "custom_data": {k: v for k, v in custom.items() if k != "parameters_yaml"} or None,
        "ros_distro": os.environ.get("ROS_DISTRO", "jazzy"),
    }


def _file_info_from_summary(path: Path) -> tuple[_FileInfo, dict[str, str]]:
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        if summary is None or summary.statistics is None:
            raise BagError(f"{path} has no summary")
        stats = summary.statistics
        topics = {}
        for cid, channel in summary.channels.items():
            schema = summary.schemas.get(channel.schema_id)
            topics[channel.topic] = (schema.name if schema else "", channel.metadata.get("offered_qos_profiles", ""),
                                     channel.metadata.get("topic_type_hash", ""),
                                     stats.channel_message_counts.get(cid, 0))
        custom: dict[str, str] = {}
        for md in reader.iter_metadata():
            if md.name == RUN_METADATA_NAME:
                custom = dict(md.metadata)
        return _FileInfo(path.name, stats.message_start_time, stats.message_end_time, topics), custom


def write_metadata_yaml(directory: Path | str) -> list[str]:
    """(Re)write a bag directory's metadata.yaml from the summaries of its finished files.

    Returns the names of files left out because they are unfinished (run :func:`recover` on them).
    """
    directory = Path(directory)
    infos, custom, skipped = [], {}, []
    for path in bag_files(directory):
        try:
            info, file_custom = _file_info_from_summary(path)
        except (BagError, McapError, ValueError, EOFError, struct.error):
            skipped.append(path.name)
            continue
        infos.append(info)
        custom = file_custom or custom
    doc = {"rosbag2_bagfile_information": _bag_metadata(infos, custom)}
    tmp = directory / (METADATA_FILE + ".tmp")
    tmp.write_text(yaml.safe_dump(doc, sort_keys=False, default_flow_style=False))
    tmp.replace(directory / METADATA_FILE)
    return skipped
