"""Reading a job log back: `read_log` for everything at once, `LogReader` to stream a long log.

The reader trusts nothing in the file. It verifies as it goes (unless told not
to): the MCAP structure and CRCs, the channel table, every record's sequence
number and hash-chain link, and the seal. Any fault raises LogTamperedError
(altered, reordered, missing or corrupt records) or LogReadError (not a job
log, undecodable content), each naming the record; nothing in a log is ever
executed or unpickled. A log cut short by a crash is not a fault: it reads up
to the last whole record and says where the cut is.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cell.camera.yuyv import yuyv_to_bgr
from cell.joblog import channels as ch
from cell.joblog.chain import GENESIS
from cell.joblog.content import Truth
from cell.joblog.errors import ContentError, LogReadError, LogTamperedError, UnsupportedFormat
from cell.joblog.records import Event, JobRecord, Seal, Transition, decode_event, decode_image, decode_value
from cell.joblog.scan import RawMessage, Scan
from cell.joblog.verify import (Record, channel_fault, covers_faults, link_after, log_format, read_record, seal_fault,
                                sequence_fault)
from cell.values import Calibration, Frame, GripperReply, Shape


@dataclass(frozen=True)
class Cut:
    """Where a log that ends early ends: after which record, and what was lost."""

    after_record: int | None  # index (= sequence number) of the last whole record; None if there is none
    channel: str | None
    log_time_ns: int | None
    byte_offset: int
    text: str

    def describe(self) -> str:
        if self.after_record is None:
            return f"cut before its first record ({self.text})"
        return f"cut after record {self.after_record} ({self.channel}, log time {self.log_time_ns} ns): {self.text}"


@dataclass(frozen=True)
class Entry:
    """One decoded item of a log, in log order.

    `kind` and `value`: "job" JobRecord, "versions" dict, "calibration" Calibration,
    "frame" Frame (once its metadata and both images are read), "grippers"
    (frame index, GripperReply), "shape" Shape, "transition" Transition,
    "event" Event, "seal" Seal.
    """

    kind: str
    value: Any
    record: int  # index of the record that completed it
    log_time_ns: int


_KINDS = {ch.JOB: "job", ch.VERSIONS: "versions", ch.CALIBRATION: "calibration", ch.GRIPPERS: "grippers",
          ch.SHAPE: "shape", ch.STATE: "transition", ch.EVENTS: "event", ch.SEAL: "seal", ch.TRUTH: "truth"}


class LogReader:
    """Streams a log's entries, verifying each; after iterating, `cut` says where a truncated log ends."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.cut: Cut | None = None
        self.records = 0
        self.digest = GENESIS  # chain digest after the last record read
        self.finished = False  # the MCAP footer was read
        self.log_format: int | None = None  # known once the first record is read

    def _fail(self, raw: RawMessage | None, text: str, tampered: bool = False) -> LogReadError:
        where = "" if raw is None else f"record {raw.index} ({raw.topic}, log time {raw.log_time_ns} ns): "
        hint = "; `cell audit` lists every fault" if tampered else ""
        return (LogTamperedError if tampered else LogReadError)(self.path, f"{where}{text}{hint}")

    def __iter__(self) -> Iterator[Entry]:
        scan = Scan(self.path)
        pending: dict[int, dict[str, Any]] = {}
        seen_frames: set[int] = set()
        self._natives: list[Record] = []  # format 2: protobuf records since the last /cell/chain record
        self._frame: int | None = None  # format 2: the frame whose images follow
        sealed = False
        last: RawMessage | None = None
        checked_channels: set[int] = set()
        for raw in scan.messages():
            if self.log_format is None:
                self.log_format = log_format(self.path, scan.library)
            if raw.channel_id not in checked_channels:
                fault = channel_fault(scan.channels[raw.channel_id], self.log_format)
                if fault:
                    raise self._fail(raw, fault, tampered=True)
                checked_channels.add(raw.channel_id)
            if sealed:
                raise self._fail(raw, "a record follows the seal", tampered=True)
            try:
                record = read_record(raw, self.log_format)
                self._check_chain(raw, record)
                if raw.index == 0 and raw.topic != ch.JOB:
                    raise self._fail(raw, "the first record is not the job record", tampered=True)
                entry = self._entry(raw, record, pending, seen_frames)
            except UnsupportedFormat as exc:
                raise self._fail(raw, str(exc)) from None
            except ContentError as exc:
                raise self._fail(raw, str(exc), tampered=True) from None
            self.digest = link_after(self.digest, record)
            self.records += 1
            last = raw
            if entry is not None:
                sealed = entry.kind == "seal"
                yield entry
        self._end(scan, last, pending)

    def _check_chain(self, raw: RawMessage, record: Record) -> None:
        fault = sequence_fault(record)
        if fault or record.seq != raw.index:
            raise self._fail(raw, fault or f"sequence number {record.seq} where {raw.index} was due: records were "
                                           f"removed, duplicated or reordered", tampered=True)
        if record.chained and record.prev != self.digest.hex():
            raise self._fail(raw, "does not continue the hash chain: this or an earlier record was altered",
                             tampered=True)
        if not record.chained:
            self._natives.append(record)

    def _entry(self, raw: RawMessage, record: Record, pending: dict, seen_frames: set) -> Entry | None:
        topic = raw.topic
        if topic in (ch.FRAME, ch.COLOR, ch.DEPTH):
            return self._frame_part(raw, record, pending, seen_frames)
        if topic == ch.EVENTS and not record.chained:
            return Entry("event", decode_event(record.message, raw.log_time_ns), raw.index, raw.log_time_ns)
        if not record.chained:
            return None  # /tf and /cell/shape_line: derived views for Foxglove, checked by the chain only
        value = decode_value(topic, record.fields, raw.log_time_ns, self.log_format)
        if topic == ch.CHAIN:
            for faulty, text in covers_faults(value, self._natives):
                raise self._fail(faulty.raw, text, tampered=True)
            self._natives = []
        if topic not in _KINDS:
            return None
        if topic == ch.SEAL:
            fault = seal_fault(value, raw.index, None, self.digest.hex())
            if fault:
                raise self._fail(raw, fault, tampered=True)
        return Entry(_KINDS[topic], value, raw.index, raw.log_time_ns)

    def _frame_part(self, raw: RawMessage, record: Record, pending: dict, seen_frames: set) -> Entry | None:
        if raw.topic == ch.FRAME:
            meta = decode_value(ch.FRAME, record.fields, raw.log_time_ns, self.log_format)
            if meta["index"] in seen_frames:
                raise ContentError(f"frame {meta['index']} appears a second time")
            seen_frames.add(meta["index"])
            pending[meta["index"]] = meta
            self._frame = meta["index"]
            return None
        # format 2's images belong to the frame whose metadata precedes them
        index = record.fields.int("frame_index", minimum=0) if record.chained else self._frame
        parts = pending.get(index)
        key = "color_bgr" if raw.topic == ch.COLOR else "depth_z16"
        if parts is None or key in parts:
            raise ContentError(f"an image for frame {index}, which has no metadata before it or has this image already")
        image = decode_image(raw.topic, record.fields if record.chained else record.message)
        if image.ndim == 3 and image.shape[2] == 2:  # the camera's YUYV: the BGR image is librealsense's of it
            parts["color_yuyv"], image = image, yuyv_to_bgr(image)
        parts[key] = image
        if "color_bgr" in parts and "depth_z16" in parts:
            del pending[index]
            return Entry("frame", Frame(**parts), raw.index, raw.log_time_ns)
        return None

    def _end(self, scan: Scan, last: RawMessage | None, pending: dict) -> None:
        self.finished = scan.finished
        for problem in scan.problems:
            if problem.kind != "truncated":
                text = f"damaged at byte {problem.offset}: {problem.text}"
                if last is None and problem.kind == "malformed":
                    raise LogReadError(self.path, f"not a readable job log: {problem.text}")
                raise LogTamperedError(self.path, f"{text}; `cell audit` lists every fault")
            self.cut = Cut(None if last is None else last.index, None if last is None else last.topic,
                           None if last is None else last.log_time_ns, problem.offset, problem.text)
        if last is None and self.cut is None:
            raise LogReadError(self.path, "an MCAP file without records: not a job log")
        if last is None:
            raise LogReadError(self.path, f"holds no whole record: {self.cut.describe()}")
        if pending and self.cut is None:
            raise LogTamperedError(self.path, f"frame {min(pending)} lacks an image although the log is complete")


@dataclass
class LogContents:
    """Everything a log holds, decoded; `truncated` and `cut` say whether and where it ends early."""

    path: Path
    job_path: str = ""
    job_text: str = ""
    job_sha256: str = ""
    versions: dict[str, str] = field(default_factory=dict)
    calibration: Calibration | None = None
    frames: list[Frame] = field(default_factory=list)
    grippers: dict[int, GripperReply] = field(default_factory=dict)  # by frame index
    shapes: dict[int, Shape] = field(default_factory=dict)  # by frame index
    truths: dict[int, Truth] = field(default_factory=dict)  # by frame index (simulated cell only)
    transitions: list[Transition] = field(default_factory=list)
    events: list[Event] = field(default_factory=list)
    seal: Seal | None = None
    log_format: int | None = None
    records: int = 0
    chain_sha256: str = ""  # digest after the last record read (the seal's when sealed)
    truncated: bool = False
    cut: Cut | None = None
    frame_log_times_ns: dict[int, int] = field(default_factory=dict)

    def add(self, entry: Entry) -> None:
        """Take one entry from a LogReader (read_log does this for every entry)."""
        kind, value = entry.kind, entry.value
        if kind == "job":
            self.job_path, self.job_sha256, self.job_text = value.job_path, value.sha256, value.text
        elif kind == "versions":
            self.versions = value
        elif kind == "calibration":
            self.calibration = value
        elif kind == "frame":
            self.frames.append(value)
            self.frame_log_times_ns[value.index] = entry.log_time_ns
        elif kind == "grippers":
            self._once(self.grippers, value[0], value[1], "gripper reply")
        elif kind == "shape":
            self._once(self.shapes, value.frame_index, value, "shape")
        elif kind == "truth":
            self._once(self.truths, value.frame_index, value, "ground truth")
        elif kind == "transition":
            self.transitions.append(value)
        elif kind == "event":
            self.events.append(value)
        elif kind == "seal":
            self.seal = value

    def _once(self, table: dict, index: int, value: Any, what: str) -> None:
        if index in table:
            raise LogReadError(self.path, f"frame {index} has a second {what}")
        table[index] = value


def read_log(path: str | Path) -> LogContents:
    """Read a whole log into memory (an 848x480 frame takes ~2 MB: stream long logs with LogReader)."""
    reader = LogReader(path)
    contents = LogContents(path=Path(path))
    for entry in reader:
        contents.add(entry)
    contents.records = reader.records
    contents.log_format = reader.log_format
    contents.chain_sha256 = reader.digest.hex()
    contents.cut = reader.cut
    contents.truncated = reader.cut is not None
    return contents


def read_head(path: str | Path) -> LogContents:
    """The job, versions and calibration: the records before the first frame (what a tracker is built from)."""
    contents = LogContents(path=Path(path))
    for entry in LogReader(path):
        if entry.kind in ("frame", "grippers", "shape"):
            break
        contents.add(entry)
    return contents

