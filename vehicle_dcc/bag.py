"""ROS 2 MCAP bags written and read without ROS: the recording format of vehicle_dcc.

A bag is a directory laid out as ``ros2 bag record -s mcap`` lays it out::

    out/run/            the bag
      run_0.mcap        MCAP, profile "ros2": schemas "ros2msg" with the complete dependency text,
      run_1.mcap        channels "cdr" with offered_qos_profiles / topic_type_hash metadata,
      metadata.yaml     zstd-compressed chunks, message indexes, summary, rosbag2 metadata record

A single ``.mcap`` file is accepted wherever a bag is read. The serialized CDR bytes are stored
exactly as received (raw subscriptions), so nothing here needs rclpy: schemas come from the
``share/<pkg>/msg/*.msg`` files of the ROS install that built the messages, decoding from
``mcap_ros2``. The ROS side (raw subscriptions, replay) lives in vehicle_dcc/nodes/recording.py
and vehicle_dcc/commands/replay.py.

Robustness: a writer flushes every finished chunk to the operating system and finishes a chunk
at least every ``flush_interval_s``, so a hard kill loses at most the unfinished chunk;
:func:`recover` rewrites what a killed writer left behind into a clean file. A writer opened on an
existing bag adds the next file (``run_1.mcap`` ...), never overwrites.
"""
from __future__ import annotations

import io
import json
import math
import os
import re
import struct
import sys
import time
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from . import __version__
from . import plant_state
from . import topics as topic_names
from .errors import BagError

PROFILE = "ros2"
SCHEMA_ENCODING = "ros2msg"
MESSAGE_ENCODING = "cdr"
METADATA_FILE = "metadata.yaml"
ROSBAG2_METADATA_VERSION = 9  # the metadata.yaml layout of rosbag2 on Jazzy
RUN_METADATA_NAME = "vehicle_dcc"  # our MCAP metadata record: scenario, controller, parameters, version
ROSBAG2_METADATA_NAME = "rosbag2"  # what rosbag2_storage_mcap writes: {"serialized_metadata": yaml}
DEFINITION_SEPARATOR = "=" * 80
_MCAP_MAGIC = b"\x89MCAP0\r\n"
_PRIMITIVE_TYPES = frozenset({
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
    "int32", "uint32", "int64", "uint64", "string", "wstring",
})
# A field's type at the start of a line: "pkg/Type[] name", "float64[9] name" (as rosbag2 parses .msg).
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_BOUNDED_STRING = re.compile(r"^w?string<=\d+$")


# --------------------------------------------------------------------------- message definitions

def interface_share_dirs() -> list[Path]:
    """Where ``<pkg>/msg/<Type>.msg`` files are looked up: AMENT_PREFIX_PATH, then this interpreter's prefix."""
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    prefixes.append(sys.prefix)
    seen: list[Path] = []
    for prefix in prefixes:
        share = Path(prefix) / "share"
        if share.is_dir() and share not in seen:
            seen.append(share)
    return seen


def split_type_name(type_name: str) -> tuple[str, str]:
    """``"sensor_msgs/msg/Imu"`` or ``"sensor_msgs/Imu"`` -> ``("sensor_msgs", "Imu")``."""
    parts = type_name.split("/")
    if len(parts) == 3 and parts[1] == "msg":
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise BagError(f"message type {type_name!r} is not of the form package/msg/Type")


def _message_file(type_name: str, suffix: str) -> Path:
    package, name = split_type_name(type_name)
    for share in interface_share_dirs():
        candidate = share / package / "msg" / f"{name}{suffix}"
        if candidate.is_file():
            return candidate
    searched = ", ".join(str(s) for s in interface_share_dirs())
    raise BagError(f"no definition {package}/msg/{name}{suffix} for message type {type_name!r} (searched {searched})")


def _dependencies(text: str, package: str) -> list[str]:
    deps: set[str] = set()
    for match in _FIELD_TYPE.finditer(text):
        token = match.group(1)
        if token in _PRIMITIVE_TYPES or _BOUNDED_STRING.match(token):
            continue
        deps.add(token if "/" in token else f"{package}/{token}")
    return sorted(deps)  # rosbag2 keeps them in a std::set: sorted order


def message_definition_text(type_name: str) -> str:
    """The complete ``ros2msg`` definition of a type, built as rosbag2 builds it.

    The type's own .msg text first, then every nested type depth first in sorted order, each once,
    after a line of 80 ``=`` and a ``MSG: pkg/Type`` line (the name as the field spells it).
    """
    seen: set[str] = set()

    def append(name: str) -> str:
        package, _ = split_type_name(name)
        text = _message_file(name, ".msg").read_text()
        out = text
        for dep in _dependencies(text, package):
            if dep not in seen:
                seen.add(dep)
                out += f"\n{DEFINITION_SEPARATOR}\nMSG: {dep}\n" + append(dep)
        return out

    return append(type_name)


def type_description_hash(type_name: str) -> str:
    """REP 2011 type hash (``RIHS01_...``) from the rosidl-generated ``<Type>.json``; "" if not there."""
    package, name = split_type_name(type_name)
    try:
        doc = json.loads(_message_file(type_name, ".json").read_text())
    except (BagError, ValueError):
        return ""
    full = f"{package}/msg/{name}"
    for entry in doc.get("type_hashes", []):
        if entry.get("type_name") == full:
            return str(entry.get("hash_string", ""))
    return ""


def canonical_type_name(type_name: str) -> str:
    package, name = split_type_name(type_name)
    return f"{package}/msg/{name}"


# --------------------------------------------------------------------------- QoS as rosbag2 stores it

_INFINITE = (9223372036, 854775807)  # RMW_DURATION_INFINITE as sec, nsec


@dataclass(frozen=True)
class QosProfile:
    """One offered QoS profile in rosbag2's metadata version 9 vocabulary (strings, sec/nsec pairs)."""

    history: str = "keep_last"
    depth: int = 10
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline: tuple[int, int] = _INFINITE
    lifespan: tuple[int, int] = _INFINITE
    liveliness: str = "automatic"
    liveliness_lease_duration: tuple[int, int] = _INFINITE
    avoid_ros_namespace_conventions: bool = False

    def to_dict(self) -> dict[str, Any]:
        def t(v: tuple[int, int]) -> dict[str, int]:
            return {"sec": int(v[0]), "nsec": int(v[1])}

        return {
            "history": self.history, "depth": int(self.depth), "reliability": self.reliability,
            "durability": self.durability, "deadline": t(self.deadline), "lifespan": t(self.lifespan),
            "liveliness": self.liveliness, "liveliness_lease_duration": t(self.liveliness_lease_duration),
            "avoid_ros_namespace_conventions": bool(self.avoid_ros_namespace_conventions),
        }


def qos_profiles_yaml(profiles: Sequence[QosProfile]) -> str:
    """The ``offered_qos_profiles`` channel metadata string (a YAML sequence, as rosbag2 dumps it)."""
    return yaml.safe_dump([p.to_dict() for p in profiles], sort_keys=False, default_flow_style=False)


# --------------------------------------------------------------------------- topic selection

@dataclass(frozen=True)
class TopicSelection:
    """Which topics to record or read: exact names and/or a regular expression (full match), minus excludes.

    Empty ``names`` and no ``regex`` selects everything, as ``ros2 bag record --all`` does.
    """

    names: tuple[str, ...] = ()
    regex: str | None = None
    exclude_regex: str | None = None

    def __post_init__(self) -> None:
        for label, pattern in (("regex", self.regex), ("exclude_regex", self.exclude_regex)):
            if pattern is not None:
                try:
                    re.compile(pattern)
                except re.error as err:
                    raise BagError(f"topic {label} {pattern!r} is not a valid regular expression: {err}") from err

    def selects(self, topic: str) -> bool:
        if self.exclude_regex is not None and re.fullmatch(self.exclude_regex, topic):
            return False
        if not self.names and self.regex is None:
            return True
        return topic in self.names or (self.regex is not None and re.fullmatch(self.regex, topic) is not None)


# --------------------------------------------------------------------------- run metadata

def run_metadata(*, scenario: str, controller: str, parameters: Mapping[str, Mapping[str, Any]],
                 extra: Mapping[str, Any] | None = None) -> dict[str, str]:
    """The ``vehicle_dcc`` metadata record: what a report needs to rebuild the run from the bag alone.

    ``parameters`` is ``ProjectConfig.to_nested()``; it is stored as YAML so ``load_run_config`` can
    rebuild the very same validated config.
    """
    record = {
        "scenario": str(scenario),
        "controller": str(controller),
        "project_version": __version__,
        "parameters_yaml": yaml.safe_dump({k: dict(v) for k, v in parameters.items()}, sort_keys=True),
        "created_unix_ns": str(time.time_ns()),
    }
    for key, value in (extra or {}).items():
        record[str(key)] = value if isinstance(value, str) else json.dumps(value)
    return record


def load_run_config(metadata: Mapping[str, str]):
    """The ProjectConfig a run used, from its ``vehicle_dcc`` metadata record."""
    from .params import config_from_nested, load_yaml  # noqa: PLC0415 - keeps bag.py light to import

    if "parameters_yaml" not in metadata:
        raise BagError("the bag's vehicle_dcc metadata has no parameters_yaml: it was not recorded by vehicle_dcc "
                       "with run metadata")
    nested = load_yaml(metadata["parameters_yaml"], where="bag metadata parameters_yaml")
    return config_from_nested(nested, source="bag metadata")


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


# --------------------------------------------------------------------------- writing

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


_FILE_INDEX = re.compile(r"^(?P<stem>.+)_(?P<index>\d+)\.mcap(?:\.truncated)?$")


def bag_files(path: Path | str) -> list[Path]:
    """The .mcap files of a bag (directory in file-index order, or the one file)."""
    path = Path(path)
    if path.is_file():
        return [path]
    if not path.is_dir():
        raise BagError(f"no bag at {path}: neither an .mcap file nor a bag directory")
    files = [p for p in path.iterdir() if p.suffix == ".mcap" and p.is_file()]

    def index(p: Path) -> tuple[int, str]:
        m = _FILE_INDEX.match(p.name)
        return (int(m.group("index")) if m else -1, p.name)

    files.sort(key=index)
    if not files:
        raise BagError(f"bag directory {path} holds no .mcap file")
    return files


def _is_bag_dir(path: Path) -> bool:
    return path.is_dir() and ((path / METADATA_FILE).is_file() or any(
        p.suffix == ".mcap" and p.is_file() for p in path.iterdir()))


def bag_runs(path: Path | str) -> list[Path]:
    """The recordings ``path`` holds, one path per run, each readable by :class:`BagReader`.

    - an ``.mcap`` file, or a bag directory (``metadata.yaml``, or ``<dir>_<i>.mcap`` files as a
      recorder names them): that one bag;
    - a directory of bag directories (``compare --record DIR`` writes ``DIR/hps/``, ``DIR/mpid/``,
      ``DIR/dcc/``): each of them, HPS, M-PID, DCC first, then the rest by name;
    - a directory of bare ``.mcap`` files named otherwise (``compare --record`` before it wrote bag
      directories: ``convex10_hps.mcap`` ...): each file as a bag of its own, never one merged bag.
    """
    path = Path(path)
    if path.is_file():
        return [path]
    if not path.is_dir():
        raise BagError(f"no bag at {path}: neither an .mcap file nor a bag directory")
    if (path / METADATA_FILE).is_file():
        return [path]
    files = sorted(p for p in path.iterdir() if p.suffix == ".mcap" and p.is_file())
    if files:
        own = [p for p in files if (m := _FILE_INDEX.match(p.name)) and m.group("stem") == path.name]
        if len(own) == len(files):
            return [path]
        if own:
            raise BagError(f"{path} mixes the files of a bag ({', '.join(p.name for p in own)}) with other .mcap "
                           f"files ({', '.join(p.name for p in files if p not in own)}); give each file by itself")
        return files
    order = {"hps": 0, "mpid": 1, "dcc": 2}
    runs = sorted((p for p in path.iterdir() if _is_bag_dir(p)), key=lambda p: (order.get(p.name, 3), p.name))
    if not runs:
        raise BagError(f"no bag at {path}: it holds no .mcap file, no metadata.yaml and no bag directory")
    return runs


def _next_file(directory: Path) -> Path:
    used = [int(m.group("index")) for p in directory.iterdir() if (m := _FILE_INDEX.match(p.name))]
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


# --------------------------------------------------------------------------- metadata.yaml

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


# --------------------------------------------------------------------------- reading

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


def _check_magic(path: Path) -> None:
    try:
        with open(path, "rb") as f:
            head = f.read(8)
    except OSError as err:
        raise BagError(f"cannot read {path}: {err.strerror}") from err
    if head != _MCAP_MAGIC:
        raise BagError(f"{path} is not an MCAP file (it does not start with the MCAP magic bytes)")


def _scan_records(path: Path) -> tuple[list[Any], BaseException | None]:
    """Every record that can be read from the start of a file, and the error that stopped the scan."""
    records: list[Any] = []
    try:
        with open(path, "rb") as f:
            for record in StreamReader(f, skip_magic=False, validate_crcs=True).records:
                records.append(record)
    except _read_errors() as err:  # a truncated or corrupt tail
        return records, err
    return records, None


def _is_finished(path: Path) -> bool:
    try:
        with open(path, "rb") as f:
            f.seek(-8, io.SEEK_END)
            if f.read(8) != _MCAP_MAGIC:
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
            _check_magic(f)
        for f in self.files:
            if not _is_finished(f):
                records, err = _scan_records(f)
                n = sum(isinstance(r, Message) for r in records)
                raise BagError(
                    f"{f} is truncated or corrupt ({type(err).__name__ if err else 'no summary'}): "
                    f"{n} messages can be read from it; `vehicle-dcc bag recover {self.path}` "
                    f"(vehicle_dcc.bag.recover) rewrites them into a clean file")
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


# --------------------------------------------------------------------------- the run record in a bag

PLANT_STATE_TOPIC = topic_names.PLANT_STATE
PLANT_STATE_TYPE = plant_state.TYPE  # vehicle_dcc_msgs/msg/PlantState; the field names: vehicle_dcc.plant_state


def record_from_bag(path: Path | str):
    """Rebuild the run's :class:`~vehicle_dcc.engine.RunRecord` and its config from a bag alone.

    Needs the bag's ``vehicle_dcc`` metadata (parameters) and the ``/plant/state`` topic
    (``vehicle_dcc_msgs/PlantState``, or the previous versions' ``std_msgs/Float64MultiArray``). Steps
    are taken in step order, each once (the first message of a step; a duplicate must be identical).
    """
    import numpy as np  # noqa: PLC0415

    from .engine import COMMAND_FIELDS, RunRecord  # noqa: PLC0415

    reader = BagReader(path)
    state_topic = bag_topic(reader, PLANT_STATE_TOPIC)
    if state_topic not in reader.topics:
        raise BagError(f"bag {reader.path} has no {state_topic} topic (the plant's per-step record); "
                       f"it holds {', '.join(sorted(reader.topics))}. Record the run with the imu_logger of "
                       "this version to report from the bag")
    config = load_run_config(reader.run_metadata)
    corners = config.vehicle.geometry.ids
    # This version's PlantState, or a previous version's Float64MultiArray (still read: old bags load).
    read_row = plant_state.reader_for(reader.topics[state_topic].type_name,
                                      (reader.run_metadata or {}).get("project_version"))
    rows: dict[int, tuple[dict[str, Any], dict[str, list[float]] | None]] = {}
    first_raw: dict[int, bytes] = {}
    bag = BagReader(path, topics=[state_topic])
    for msg, decoded in bag.decoded():
        step, row, commands = read_row(decoded)
        if step in first_raw:
            if first_raw[step] != msg.data:
                raise BagError(f"{state_topic}: step {step} recorded twice with different values")
            continue
        first_raw[step] = msg.data
        rows[step] = (row, commands)
    if not rows:
        raise BagError(f"bag {reader.path}: {state_topic} holds no messages")
    steps = sorted(rows)
    missing = sorted(set(range(steps[0], steps[-1] + 1)) - set(steps))
    if steps[0] != 0 or missing:
        raise BagError(f"bag {reader.path}: {state_topic} lacks steps "
                       f"{([*range(0, steps[0])] + missing)[:10]} (of {steps[-1] + 1}); the record cannot be rebuilt")
    signals: dict[str, np.ndarray] = {}
    for key in rows[steps[0]][0]:
        signals[key] = np.array([rows[k][0][key] for k in steps], dtype=np.float64)
    n = len(corners)
    for key, _, dtype in COMMAND_FIELDS:
        values = [rows[k][1][key] if rows[k][1] is not None else [0] * n for k in steps]
        signals[key] = np.array(values, dtype=np.float64).astype(dtype)
    return RunRecord(tuple(corners), config.simulation.control_period_s, signals), config, reader.run_metadata


# --------------------------------------------------------------------------- recovery

@dataclass
class RecoveryReport:
    file: Path
    messages: int
    topics: dict[str, int] = field(default_factory=dict)
    kept_original: Path | None = None
    stop_reason: str = ""


def recover(path: Path | str, *, output: Path | str | None = None) -> list[RecoveryReport]:
    """Rewrite what a killed recorder left behind into clean, finished MCAP files.

    Reads every record from the start of each unfinished file until the first unreadable one
    (the chunk being written at the kill), keeping schemas, channels, metadata and messages.
    In a bag directory each unfinished ``x.mcap`` is renamed to ``x.mcap.truncated`` and replaced by
    the clean file; metadata.yaml is rewritten. For a single file, ``output`` (default
    ``<stem>.recovered.mcap``) receives the clean copy and the original is left as it is.
    Finished files are left alone.
    """
    path = Path(path)
    runs = bag_runs(path)
    if runs != [path]:  # a directory of runs: each bag by itself
        if output is not None:
            raise BagError(f"{path} holds {len(runs)} recordings: recover them one by one to give an output")
        return [report for run in runs for report in recover(run)]
    reports = []
    files = bag_files(path)
    for f in files:
        _check_magic(f)
    for f in files:
        if _is_finished(f):
            continue
        records, err = _scan_records(f)
        if path.is_dir():
            kept = f.with_name(f.name + ".truncated")
            f.rename(kept)
            target, source = f, kept
        else:
            target = Path(output) if output is not None else f.with_name(f.stem + ".recovered.mcap")
            if target.exists():
                raise BagError(f"recovery output {target} already exists")
            source = f
            kept = None
        report = RecoveryReport(file=target, messages=0, kept_original=kept,
                                stop_reason=f"{type(err).__name__}: {err}" if err else "end of file without summary")
        schemas: dict[int, Schema] = {}
        channels: dict[int, Channel] = {}
        with open(target, "xb") as out:
            writer = Writer(out, compression=CompressionType.ZSTD)
            header = next((r for r in records if type(r).__name__ == "Header"), None)
            writer.start(profile=getattr(header, "profile", PROFILE) or PROFILE,
                         library=f"vehicle_dcc/{__version__} recover of {source.name}")
            schema_ids: dict[int, int] = {}
            channel_ids: dict[int, int] = {}
            for record in records:
                if isinstance(record, Schema) and record.id not in schemas:
                    schemas[record.id] = record
                    schema_ids[record.id] = writer.register_schema(record.name, record.encoding, record.data)
                elif isinstance(record, Channel) and record.id not in channels:
                    channels[record.id] = record
                    channel_ids[record.id] = writer.register_channel(
                        record.topic, record.message_encoding, schema_ids.get(record.schema_id, 0),
                        dict(record.metadata))
                elif isinstance(record, Metadata):
                    writer.add_metadata(record.name, dict(record.metadata))
                elif isinstance(record, Message) and record.channel_id in channel_ids:
                    writer.add_message(channel_ids[record.channel_id], record.log_time, record.data,
                                       record.publish_time, record.sequence)
                    report.messages += 1
                    topic = channels[record.channel_id].topic
                    report.topics[topic] = report.topics.get(topic, 0) + 1
            writer.finish()
        reports.append(report)
    if path.is_dir():
        write_metadata_yaml(path)
    return reports


__all__ = [
    "PLANT_STATE_TOPIC", "PLANT_STATE_TYPE", "record_from_bag",
    "BagInfo", "BagMessage", "BagReader", "BagWriter", "QosProfile", "RecoveryReport", "TopicSelection", "bag_files",
    "bag_info", "bag_namespace", "bag_runs", "bag_topic", "scenario_name",
    "load_run_config", "message_definition_text", "qos_profiles_yaml", "read_bag", "recover", "run_metadata",
    "type_description_hash", "write_metadata_yaml",
]
