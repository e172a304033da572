"""Reading a bag: :class:`BagReader` over one run's MCAP files, :func:`bag_info`, :func:`read_bag`.
"""
from __future__ import annotations

import io
import struct
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Message, Schema
from mcap.stream_reader import StreamReader

from .. import topics as topic_names
from ..errors import BagError
from .definitions import MESSAGE_ENCODING, SCHEMA_ENCODING
from .files import MCAP_MAGIC, METADATA_FILE, ROSBAG2_METADATA_NAME, RUN_METADATA_NAME, bag_files


def bag_namespace(reader: "BagReader") -> str:
    """The ROS namespace the run of a bag ran in: its ``vehicle_dcc`` metadata says (``namespace``);
    a bag without it (recorded before namespaces, or by another recorder) is read from where the
    plant's or a corner's topics are, else the root namespace."""
    stored = reader.run_metadata.get("namespace")
    if stored:
        return stored
    for name in (topic_names.PLANT_STATE, topic_names.IMU, topic_names.corner_pressure("l1")):
        for topic in sorted(reader.topics):
            if topic.endswith("/" + name):
                return topic[:-len(name) - 1] or topic_names.ROOT_NAMESPACE
    return topic_names.ROOT_NAMESPACE


def bag_topic(reader: "BagReader", name: str) -> str:
    """The name topic ``name`` (as vehicle_dcc.topics spells it) has in this bag: resolved in the run's
    namespace, or its name before the names became relative (the IMU's ``/imu``) if only that is there."""
    full = topic_names.resolve(name, bag_namespace(reader))
    legacy = topic_names.LEGACY_NAMES.get(name)
    if full not in reader.topics and legacy is not None and legacy in reader.topics:
        return legacy
    return full




@dataclass(frozen=True)
class BagMessage:
    """One stored message: the serialized CDR bytes exactly as recorded, with its times."""

    topic: str
    type_name: str
    log_time_ns: int
    publish_time_ns: int
    sequence: int
    data: bytes


@dataclass
class TopicInfo:
    topic: str
    type_name: str
    message_count: int
    offered_qos_yaml: str
    definition: str


def _read_errors() -> tuple[type[BaseException], ...]:
    # MemoryError/OverflowError: a corrupt length field asks the reader for an absurd buffer;
    # ZstdError: a corrupt compressed chunk.
    from zstandard import ZstdError  # noqa: PLC0415 - the mcap reader's own zstd backend

    return (McapError, ValueError, EOFError, KeyError, struct.error, OSError, RuntimeError, MemoryError,
            OverflowError, ZstdError, yaml.YAMLError)


def check_magic(path: Path) -> None:
    try:
        with open(path, "rb") as f:
            head = f.read(8)
    except OSError as err:
        raise BagError(f"cannot read {path}: {err.strerror}") from err
    if head != MCAP_MAGIC:
        raise BagError(f"{path} is not an MCAP file (it does not start with the MCAP magic bytes)")


def scan_records(path: Path) -> tuple[list[Any], BaseException | None]:
    """Every record that can be read from the start of a file, and the error that stopped the scan."""
    records: list[Any] = []
    try:
        with open(path, "rb") as f:
            for record in StreamReader(f, skip_magic=False, validate_crcs=True).records:
                records.append(record)
    except _read_errors() as err:  # a truncated or corrupt tail
        return records, err
    return records, None


def is_finished(path: Path) -> bool:
    try:
        with open(path, "rb") as f:
            f.seek(-8, io.SEEK_END)
            if f.read(8) != MCAP_MAGIC:
                return False
            f.seek(0)
            return make_reader(f).get_summary() is not None
    except _read_errors():
        return False


class BagReader:
    """Reads a bag (directory or .mcap file). Bad input raises BagError saying what could be read.

    ``topics``: names to read (each must exist in the bag, else BagError); None reads all.
    """

    def __init__(self, path: Path | str, *, topics: Iterable[str] | None = None) -> None:
        self.path = Path(path)
        self.files = bag_files(self.path)
        for f in self.files:
            check_magic(f)
        for f in self.files:
            if not is_finished(f):
                records, err = scan_records(f)
                n = sum(isinstance(r, Message) for r in records)
                raise BagError(
                    f"{f} is truncated or corrupt ({type(err).__name__ if err else 'no summary'}): "
                    f"{n} messages can be read from it; `vehicle-dcc bag recover {self.path}` "
                    f"(vehicle_dcc.recording.recover) rewrites them into a clean file")
        self.topics: dict[str, TopicInfo] = {}
        self.run_metadata: dict[str, str] = {}
        self.rosbag2_metadata: dict[str, Any] = {}
        self.start_ns: int | None = None  # log time of the first and the last message of every file
        self.end_ns: int | None = None
        self._file_runs: dict[str, tuple[str, str]] = {}
        for f in self.files:
            try:
                self._read_summary(f)
            except _read_errors() as err:  # a finished file whose summary or metadata is damaged
                raise BagError(f"{f} is corrupt ({type(err).__name__}: {err}); `vehicle-dcc bag recover` "
                               "may still rescue its messages") from err
        if len(set(self._file_runs.values())) > 1:
            # Files of different runs (a directory of the old compare --record's bare .mcap files) would
            # merge into one run with every step recorded several times.
            described = ", ".join(f"{name}: {c or '?'} on {sc or '?'}" for name, (c, sc) in self._file_runs.items())
            raise BagError(f"{self.path} holds the recordings of different runs ({described}); read each file by "
                           f"itself (vehicle-dcc report and bag info take the directory and report each run)")
        if topics is not None:
            wanted = list(topics)
            unknown = [t for t in wanted if t not in self.topics]
            if unknown:
                raise BagError(f"topic(s) {', '.join(unknown)} not in bag {self.path} "
                               f"(it holds: {', '.join(sorted(self.topics))})")
            self.selected: set[str] | None = set(wanted)
        else:
            self.selected = None

    def _read_summary(self, f: Path) -> None:
        with open(f, "rb") as stream:
            reader = make_reader(stream)
            summary = reader.get_summary()
            if summary is None or summary.statistics is None:
                raise ValueError("the summary or its statistics record is missing")
            for cid, ch in summary.channels.items():
                schema = summary.schemas[ch.schema_id]
                info = self.topics.get(ch.topic)
                count = summary.statistics.channel_message_counts.get(cid, 0)
                if info is None:
                    self.topics[ch.topic] = TopicInfo(ch.topic, schema.name, count,
                                                      ch.metadata.get("offered_qos_profiles", ""),
                                                      schema.data.decode())
                else:
                    info.message_count += count
            stats = summary.statistics
            if stats.message_count:
                self.start_ns = stats.message_start_time if self.start_ns is None else \
                    min(self.start_ns, stats.message_start_time)
                self.end_ns = stats.message_end_time if self.end_ns is None else max(self.end_ns, stats.message_end_time)
            for md in reader.iter_metadata():
                if md.name == RUN_METADATA_NAME:
                    self._file_runs[f.name] = (md.metadata.get("controller", ""), md.metadata.get("scenario", ""))
                if md.name == RUN_METADATA_NAME and not self.run_metadata:
                    self.run_metadata = dict(md.metadata)
                elif md.name == ROSBAG2_METADATA_NAME and not self.rosbag2_metadata:
                    self.rosbag2_metadata = yaml.safe_load(md.metadata.get("serialized_metadata", "")) or {}

    def __enter__(self) -> "BagReader":
        return self

    def __exit__(self, *exc: object) -> None:
        pass

    @property
    def message_count(self) -> int:
        return sum(t.message_count for t in self.topics.values() if self.selected is None or t.topic in self.selected)

    def messages(self) -> Iterator[BagMessage]:
        """Every selected message, file by file, in log-time order within a file."""
        read = 0
        for path in self.files:
            with open(path, "rb") as stream:
                reader = make_reader(stream, validate_crcs=True)
                try:
                    for schema, channel, message in reader.iter_messages(
                            topics=None if self.selected is None else sorted(self.selected), log_time_order=True):
                        read += 1
                        yield BagMessage(channel.topic, schema.name if schema else "", message.log_time,
                                         message.publish_time, message.sequence, message.data)
                except _read_errors() as err:
                    raise BagError(f"{path} is corrupt ({type(err).__name__}: {err}): {read} messages were read "
                                   f"before the damage") from err

    __iter__ = messages

    def decoded(self) -> Iterator[tuple[BagMessage, Any]]:
        """Messages with a decoded object (mcap_ros2 dynamic types: fields as attributes), no rclpy needed."""
        from mcap_ros2.decoder import DecoderFactory  # noqa: PLC0415

        factory = DecoderFactory()
        decoders: dict[str, Any] = {}
        for msg in self.messages():
            decoder = decoders.get(msg.topic)
            if decoder is None:
                info = self.topics[msg.topic]
                # The factory caches decoders by schema id: give each topic its own.
                schema = Schema(id=len(decoders) + 1, name=info.type_name, encoding=SCHEMA_ENCODING, data=info.definition.encode())
                decoder = decoders[msg.topic] = factory.decoder_for(MESSAGE_ENCODING, schema)
            yield msg, decoder(msg.data)


def scenario_name(metadata: Mapping[str, str]) -> str:
    """The scenario's name from a bag's run metadata; "" when the bag does not say.

    Bags of this version store the name with the whole YAML (``scenario_yaml``). Older ones stored
    what the logger was given: a built-in name, a user's YAML path (its stem is the scenario's default
    name), or the orchestrator's temporary ``.../vehicle_dcc_run_*/scenario.yaml``, which names nothing.
    """
    value = str(metadata.get("scenario", ""))
    if "scenario_yaml" in metadata or not value.endswith((".yaml", ".yml")):
        return value
    path = Path(value)
    if path.stem == "scenario" and path.parent.name.startswith("vehicle_dcc_run_"):
        return ""
    return path.stem


@dataclass
class BagInfo:
    """What ``vehicle-dcc bag info`` prints, as ``ros2 bag info`` prints it, plus per-topic rates."""

    path: Path
    files: list[Path]
    size_bytes: int
    message_count: int
    start_ns: int | None
    end_ns: int | None
    topics: list[TopicInfo]
    run_metadata: dict[str, str]

    @property
    def duration_s(self) -> float:
        return 0.0 if self.start_ns is None else (self.end_ns - self.start_ns) / 1e9

    def rate_hz(self, topic: TopicInfo) -> float | None:
        """Messages per second of log time: (count - 1) intervals over the bag's duration; None for fewer
        than two messages or a bag of no duration.

        Exact for a topic that runs at a steady rate from the bag's first message to its last, as every
        per-step topic of a run does (125 messages in 0.496 s are 250 Hz, not 252); read from the
        summary alone, so `bag info` stays instant on a long bag. A topic that starts late or stops
        early shows a lower rate than it had while it ran.
        """
        if topic.message_count < 2 or self.duration_s <= 0.0:
            return None
        return (topic.message_count - 1) / self.duration_s


def bag_info(path: Path | str) -> BagInfo:
    """The summary of one bag (a directory or a file; see :func:`bag_runs` for a directory of runs)."""
    reader = BagReader(path)
    size = sum(f.stat().st_size for f in reader.files)
    if reader.path.is_dir() and (reader.path / METADATA_FILE).is_file():
        size += (reader.path / METADATA_FILE).stat().st_size
    return BagInfo(reader.path, reader.files, size, reader.message_count, reader.start_ns, reader.end_ns,
                   sorted(reader.topics.values(), key=lambda t: t.topic), dict(reader.run_metadata))


def read_bag(path: Path | str, topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
    """Shorthand: iterate a bag's messages (see :class:`BagReader`)."""
    yield from BagReader(path, topics=topics).messages()
