"""What makes a bag: its files, the topics it records, and the run metadata stored with it.

:func:`bag_files` and :func:`bag_runs` find a bag's MCAP files and the bags under a folder;
:class:`TopicSelection` says which topics a recorder takes; :func:`run_metadata` and
:func:`load_run_config` write and read the scenario, controller and parameters a bag was recorded with.
"""
from __future__ import annotations

import json
import re
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from .. import __version__
from ..architectures import builtin_names
from ..errors import BagError

METADATA_FILE = "metadata.yaml"
ROSBAG2_METADATA_VERSION = 9  # the metadata.yaml layout of rosbag2 on Jazzy
RUN_METADATA_NAME = "vehicle_dcc"  # our MCAP metadata record: scenario, controller, parameters, version
ROSBAG2_METADATA_NAME = "rosbag2"  # what rosbag2_storage_mcap writes: {"serialized_metadata": yaml}

MCAP_MAGIC = b"\x89MCAP0\r\n"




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
    from ..params import config_from_nested, load_yaml  # noqa: PLC0415 - keeps the recording package light to import

    if "parameters_yaml" not in metadata:
        raise BagError("the bag's vehicle_dcc metadata has no parameters_yaml: it was not recorded by vehicle_dcc "
                       "with run metadata")
    nested = load_yaml(metadata["parameters_yaml"], where="bag metadata parameters_yaml")
    return config_from_nested(nested, source="bag metadata")


FILE_INDEX = re.compile(r"^(?P<stem>.+)_(?P<index>\d+)\.mcap(?:\.truncated)?$")


def bag_files(path: Path | str) -> list[Path]:
    """The .mcap files of a bag (directory in file-index order, or the one file)."""
    path = Path(path)
    if path.is_file():
        return [path]
    if not path.is_dir():
        raise BagError(f"no bag at {path}: neither an .mcap file nor a bag directory")
    files = [p for p in path.iterdir() if p.suffix == ".mcap" and p.is_file()]

    def index(p: Path) -> tuple[int, str]:
        m = FILE_INDEX.match(p.name)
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
        own = [p for p in files if (m := FILE_INDEX.match(p.name)) and m.group("stem") == path.name]
        if len(own) == len(files):
            return [path]
        if own:
            raise BagError(f"{path} mixes the files of a bag ({', '.join(p.name for p in own)}) with other .mcap "
                           f"files ({', '.join(p.name for p in files if p not in own)}); give each file by itself")
        return files
    order = {name: i for i, name in enumerate(builtin_names())}   # hps, mpid, dcc
    runs = sorted((p for p in path.iterdir() if _is_bag_dir(p)), key=lambda p: (order.get(p.name, 3), p.name))
    if not runs:
        raise BagError(f"no bag at {path}: it holds no .mcap file, no metadata.yaml and no bag directory")
    return runs


