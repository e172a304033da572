"""Recovery of a bag whose recorder was killed: every complete message rewritten into a clean file.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from mcap.records import Channel, Message, Metadata, Schema
from mcap.writer import CompressionType, Writer

from .. import __version__
from ..errors import BagError
from .definitions import PROFILE
from .files import bag_files, bag_runs
from .reader import check_magic, is_finished, scan_records
from .writer import write_metadata_yaml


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
        check_magic(f)
    for f in files:
        if is_finished(f):
            continue
        records, err = scan_records(f)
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
