"""The checks of a log's records, in one place: the reader raises the first finding, the audit lists them all.

- `log_format`: which format a file's MCAP header declares, or "not a job log";
- `channel_fault`: a channel the format does not write, or declares otherwise;
- `read_record`: one record decoded (JSON with its `seq`/`prev`, or format 2's
  protobuf) with the digest its chain link is made from;
- `sequence_fault`: a JSON record whose header and payload disagree on its position;
- `link_after`: the chain digest after a record;
- `seal_fault`: a seal whose count or digest does not match the records before it;
- `covers_faults`: format 2's protobuf records that do not match the digest
  their `/cell/chain` record holds.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cell.joblog import channels as ch
from cell.joblog.chain import link, link_digest
from cell.joblog.errors import LogReadError
from cell.joblog.records import Seal, load_message, load_payload
from cell.joblog.scan import ChannelInfo, RawMessage


def log_format(path: Path, library: str) -> int:
    """The format version named by the MCAP header's library field; LogReadError when it names none."""
    for version in ch.FORMATS:
        prefix = ch.library_prefix(version)
        if library == prefix or library.startswith(prefix + " "):
            return version
    if library.startswith("cell.joblog/"):
        raise LogReadError(path, f"a job log of a format this reader does not know ({library[:40]!r}); it reads "
                                 f"formats {', '.join(map(str, ch.FORMATS))}")
    raise LogReadError(path, f"an MCAP file, but not a job log (written by {library[:60]!r})")


def channel_fault(info: ChannelInfo, version: int) -> str | None:
    """Why a declared channel is not one format `version` writes, or None.

    A JSON channel's schema must be the format's byte for byte; a protobuf
    channel's is the Foxglove SDK's descriptor, which may differ between SDK
    versions while meaning the same: the reader parses with its own classes.
    """
    specs = ch.accepted(version, info.topic)
    if not specs:
        return f"channel {info.topic!r} is not a job-log channel of format {version}"
    declared = (info.message_encoding, info.schema_encoding, info.schema_name)
    spec = next((s for s in specs if (s.message_encoding, s.schema_encoding, s.schema_name) == declared), None)
    if spec is None:
        return f"channel {info.topic!r} is declared as {info.schema_name!r} in {info.message_encoding!r}, not as the format says"
    if spec.chained and info.schema_data != spec.schema_bytes:
        return f"the schema of channel {info.topic!r} differs from format {version}'s"
    return None


@dataclass
class Record:
    """One record as the checks see it."""

    raw: RawMessage
    version: int
    fields: Any = None  # Fields of a JSON record
    message: Any = None  # the parsed protobuf of a format 2 Foxglove record
    payload_sha256: bytes = b""

    @property
    def chained(self) -> bool:
        """Carries `seq` and `prev` itself (every JSON record)."""
        return self.message is None

    @property
    def seq(self) -> int:
        return self.fields.value["seq"] if self.chained else self.raw.sequence

    @property
    def prev(self) -> str | None:
        return self.fields.value["prev"] if self.chained else None


def read_record(raw: RawMessage, version: int) -> Record:
    """The record decoded; ContentError when it is not what its channel holds."""
    payload_sha = hashlib.sha256(raw.payload).digest()
    spec = ch.FORMATS[version].get(raw.topic)
    if spec is not None and spec.native:
        return Record(raw, version, message=load_message(raw.schema_name or spec.schema_name, raw.payload),
                      payload_sha256=payload_sha)
    return Record(raw, version, fields=load_payload(raw.payload), payload_sha256=payload_sha)


def sequence_fault(record: Record) -> str | None:
    """A JSON record whose MCAP header and payload disagree on its sequence number."""
    if record.chained and record.raw.sequence != record.seq:
        return f"its MCAP header says sequence {record.raw.sequence}, its JSON {record.seq}"
    return None


def link_after(prev: bytes, record: Record) -> bytes:
    """The chain digest after `record`, given the digest before it."""
    raw = record.raw
    if record.version == 1:
        return link(prev, raw.topic, raw.sequence, raw.log_time_ns, raw.publish_time_ns, raw.payload)
    return link_digest(prev, raw.topic, raw.sequence, raw.log_time_ns, raw.publish_time_ns, record.payload_sha256)


def seal_fault(seal: Seal, position: int, seq: int | None, digest_before: str | None) -> str | None:
    """Why a seal at `position` (records before it) does not close the chain, or None."""
    if seal.records != position or (seq is not None and seal.records != seq):
        return f"the seal counts {seal.records} records before it, the log holds {position}"
    if digest_before is not None and seal.chain_sha256 != digest_before:
        return "the seal's chain digest is not the digest of the records before it"
    return None


def covers_faults(covers: list[tuple[int, str]], natives: list[Record]) -> list[tuple[Record, str]]:
    """Format 2: each protobuf record since the last /cell/chain record against the digest this one holds.

    A listed record that is absent is a removal, which the sequence numbers tell.
    """
    faults: list[tuple[Record, str]] = []
    listed = dict(covers)
    for record in natives:
        want = listed.get(record.raw.sequence)
        if want is None:
            faults.append((record, "its /cell/chain record does not list it: it was added or moved"))
        elif want != record.payload_sha256.hex():
            faults.append((record, "its content was changed (its sha256 is not the one its /cell/chain record holds)"))
    return faults
