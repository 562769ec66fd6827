"""A strict, cut-tolerant MCAP record scanner for untrusted files.

The mcap package's StreamReader hands back a record cut short at the end of a
killed job's file as if it were whole (its reads do not check their length),
and raises struct/unicode errors on damaged bytes. This scanner frames every
record itself, checks each length against the file, and turns every kind of
damage into a `Problem` with its byte offset:

- `truncated`: the file ends inside a record or before the footer (a cut);
- `corrupt`: a CRC, decompression or consistency check fails; the scan goes
  on after a corrupt chunk, whose length is still known;
- `malformed`: framing is broken; nothing after it can be trusted.

It yields the messages it reads with their topic, header fields and payload;
it never interprets a payload.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import zstandard
from isal.isal_zlib import crc32  # ISA-L's: 10x zlib's speed here, the same CRC-32, without the GIL
from mcap.opcode import Opcode

from cell.joblog.errors import LogReadError

MAGIC = b"\x89MCAP0\r\n"
#: Records the data section may hold besides the above; they are skipped (the data CRC covers them).
_SKIPPED_DATA = {Opcode.MESSAGE_INDEX, Opcode.ATTACHMENT, Opcode.METADATA}
#: The summary section's: repeated definitions, indexes, statistics, offsets.
_SUMMARY = {Opcode.SCHEMA, Opcode.CHANNEL, Opcode.CHUNK_INDEX, Opcode.ATTACHMENT_INDEX, Opcode.STATISTICS,
            Opcode.METADATA_INDEX, Opcode.SUMMARY_OFFSET}
#: A chunk of one frame's records is a few MB; this bound keeps a mutated size from asking for gigabytes.
MAX_CHUNK_BYTES = 256 * 2**20
_PREFIX = 9  # opcode u8 + length u64


class _Malformed(Exception):
    pass


class _Cursor:
    """Reads little-endian fields from one record body; running past its end is an error."""

    def __init__(self, data: bytes, what: str):
        self.data, self.pos, self.what = data, 0, what

    def take(self, n: int) -> bytes:
        if n < 0 or self.pos + n > len(self.data):
            raise _Malformed(f"{self.what}: a field runs past the end of the record")
        chunk = self.data[self.pos : self.pos + n]
        self.pos += n
        return chunk

    def u16(self) -> int:
        return struct.unpack("<H", self.take(2))[0]

    def u32(self) -> int:
        return struct.unpack("<I", self.take(4))[0]

    def u64(self) -> int:
        return struct.unpack("<Q", self.take(8))[0]

    def text(self) -> str:
        raw = self.take(self.u32())
        try:
            return raw.decode("utf-8")
        except UnicodeDecodeError:
            raise _Malformed(f"{self.what}: a string is not UTF-8") from None

    def rest(self) -> bytes:
        return self.take(len(self.data) - self.pos)

    def done(self) -> None:
        if self.pos != len(self.data):
            raise _Malformed(f"{self.what}: {len(self.data) - self.pos} unexpected bytes at the end of the record")


@dataclass(frozen=True)
class RawMessage:
    """One message as stored: header fields and payload bytes, uninterpreted."""

    index: int  # position among the file's messages, from 0
    topic: str
    channel_id: int
    sequence: int
    log_time_ns: int
    publish_time_ns: int
    payload: bytes
    offset: int  # byte offset of the record, or of the chunk that holds it
    schema_name: str = ""  # its channel's schema (format 2's colour: a RawImage, or a PNG CompressedImage)


@dataclass(frozen=True)
class Problem:
    kind: str  # "truncated", "corrupt" or "malformed"
    offset: int  # byte offset in the file
    text: str
    messages_before: int  # how many messages the scan had yielded when it met the problem


@dataclass(frozen=True)
class ChannelInfo:
    topic: str
    message_encoding: str
    schema_name: str
    schema_encoding: str
    schema_data: bytes


@dataclass
class Scan:
    """Scans `path`; iterate `messages()` once, then read `problems`, `finished`, `channels`."""

    path: Path
    library: str = ""
    channels: dict[int, ChannelInfo] = field(default_factory=dict)
    problems: list[Problem] = field(default_factory=list)
    finished: bool = False  # footer and closing magic read
    file_size: int = 0

    def __post_init__(self) -> None:
        self.path = Path(self.path)
        try:
            self._file = open(self.path, "rb")
        except FileNotFoundError:
            raise LogReadError(self.path, "no such file") from None
        except IsADirectoryError:
            raise LogReadError(self.path, "is a directory, not a job log") from None
        except OSError as exc:
            raise LogReadError(self.path, f"cannot open: {exc.strerror or exc}") from None
        self.file_size = self.path.stat().st_size
        if self._file.read(len(MAGIC)) != MAGIC:
            self._file.close()
            raise LogReadError(self.path, "not a job log: it does not start with the MCAP magic bytes")
        self._schemas: dict[int, tuple[str, str, bytes]] = {}
        self._channel_ids: dict[int, tuple[str, int, str]] = {}
        self._count = 0

    # -- problems -------------------------------------------------------------------------------
    def _problem(self, kind: str, offset: int, text: str) -> None:
        self.problems.append(Problem(kind, offset, text, self._count))

    # -- the scan -------------------------------------------------------------------------------
    def messages(self) -> Iterator[RawMessage]:
        """Every readable message in file order; problems are collected, never raised."""
        try:
            yield from self._scan()
        finally:
            self._file.close()

    def _read_record(self, offset: int) -> tuple[int, bytes] | None:
        """(opcode, body) of the record at `offset`, or None after noting a cut."""
        prefix = self._file.read(_PREFIX)
        if len(prefix) < _PREFIX:
            where = "ends" if not prefix else f"ends {len(prefix)} bytes into a record header"
            self._problem("truncated", offset, f"the file {where} at byte {offset + len(prefix)}, before the MCAP footer")
            return None
        opcode, length = struct.unpack("<BQ", prefix)
        remaining = self.file_size - offset - _PREFIX
        if length > remaining:
            self._problem("truncated", offset, f"the record at byte {offset} needs {length} bytes, the file holds {remaining} more")
            return None
        return opcode, self._file.read(length)

    def _scan(self) -> Iterator[RawMessage]:
        offset = len(MAGIC)
        crc = crc32(MAGIC)
        first = True
        while True:
            record = self._read_record(offset)
            if record is None:
                return
            opcode, body = record
            try:
                if first and opcode != Opcode.HEADER:
                    raise _Malformed(f"the first record is opcode 0x{opcode:02x}, not the MCAP header")
                first = False
                if opcode == Opcode.DATA_END:
                    self._data_end(body, offset, crc)
                    self._summary(offset + _PREFIX + len(body))
                    return
                crc = crc32(body, crc32(struct.pack("<BQ", opcode, len(body)), crc))
                if opcode == Opcode.HEADER:
                    self._header(body)
                elif opcode == Opcode.CHUNK:
                    yield from self._chunk(body, offset)
                elif opcode in (Opcode.SCHEMA, Opcode.CHANNEL, Opcode.MESSAGE):
                    message = self._definition_or_message(opcode, body, offset)
                    if message is not None:
                        yield message
                elif opcode not in _SKIPPED_DATA:
                    raise _Malformed(f"unexpected record opcode 0x{opcode:02x} in the data section")
            except _Malformed as exc:
                self._problem("malformed", offset, f"record at byte {offset}: {exc}")
                return
            offset += _PREFIX + len(body)

    def _header(self, body: bytes) -> None:
        cursor = _Cursor(body, "header")
        cursor.text()  # profile: unused by job logs
        self.library = cursor.text()
        cursor.done()

    def _definition_or_message(self, opcode: int, body: bytes, offset: int) -> RawMessage | None:
        if opcode == Opcode.SCHEMA:
            self._schema(body)
        elif opcode == Opcode.CHANNEL:
            self._channel(body, offset)
        else:
            return self._message(body, offset)
        return None

    def _schema(self, body: bytes) -> None:
        cursor = _Cursor(body, "schema")
        schema_id, name, encoding = cursor.u16(), cursor.text(), cursor.text()
        data = cursor.take(cursor.u32())
        cursor.done()
        if self._schemas.setdefault(schema_id, (name, encoding, data)) != (name, encoding, data):
            raise _Malformed(f"schema {schema_id} is declared twice with different contents")

    def _channel(self, body: bytes, offset: int) -> None:
        cursor = _Cursor(body, "channel")
        channel_id, schema_id, topic, encoding = cursor.u16(), cursor.u16(), cursor.text(), cursor.text()
        metadata = _Cursor(cursor.take(cursor.u32()), "channel metadata")
        while metadata.pos < len(metadata.data):
            metadata.text(), metadata.text()
        cursor.done()
        if self._channel_ids.setdefault(channel_id, (topic, schema_id, encoding)) != (topic, schema_id, encoding):
            raise _Malformed(f"channel {channel_id} is declared twice with different contents")
        name, schema_encoding, data = self._schemas.get(schema_id, ("", "", b""))
        self.channels[channel_id] = ChannelInfo(topic, encoding, name, schema_encoding, data)

    def _message(self, body: bytes, offset: int) -> RawMessage | None:
        cursor = _Cursor(body, "message")
        channel_id, sequence, log_time, publish_time = cursor.u16(), cursor.u32(), cursor.u64(), cursor.u64()
        payload = cursor.rest()
        info = self.channels.get(channel_id)
        if info is None:
            self._problem("corrupt", offset, f"a message at byte {offset} names channel {channel_id}, which the file never declares")
            return None
        message = RawMessage(self._count, info.topic, channel_id, sequence, log_time, publish_time, payload, offset,
                             info.schema_name)
        self._count += 1
        return message

    def _chunk(self, body: bytes, offset: int) -> Iterator[RawMessage]:
        cursor = _Cursor(body, "chunk")
        start_ns, end_ns, size, crc = cursor.u64(), cursor.u64(), cursor.u64(), cursor.u32()
        compression = cursor.text()
        compressed = cursor.take(cursor.u64())
        cursor.done()
        try:
            records = _decompress(compression, compressed, size)
        except _Malformed as exc:
            self._problem("corrupt", offset, f"chunk at byte {offset}: {exc}")
            return
        if crc32(records) != crc:
            self._problem("corrupt", offset, f"chunk at byte {offset}: its records do not match its CRC")
            return
        inner = _Cursor(records, f"chunk at byte {offset}")
        messages = []
        try:
            while inner.pos < len(records):
                opcode, length = struct.unpack("<BQ", inner.take(_PREFIX))
                if opcode not in (Opcode.SCHEMA, Opcode.CHANNEL, Opcode.MESSAGE):
                    raise _Malformed(f"opcode 0x{opcode:02x} inside a chunk")
                message = self._definition_or_message(opcode, inner.take(length), offset)
                if message is not None:
                    messages.append(message)
        except _Malformed as exc:
            self._count -= len(messages)
            self._problem("corrupt", offset, f"chunk at byte {offset}: {exc}")
            return
        times = [m.log_time_ns for m in messages]
        if times and (min(times) != start_ns or max(times) != end_ns):
            self._count -= len(messages)
            self._problem("corrupt", offset, f"chunk at byte {offset}: its time range does not match its messages")
            return
        yield from messages

    def _data_end(self, body: bytes, offset: int, crc: int) -> None:
        cursor = _Cursor(body, "data end")
        stored = cursor.u32()
        cursor.done()
        if stored != crc:
            self._problem("corrupt", offset, "the data section does not match the CRC in its data-end record: bytes were changed")

    def _summary(self, offset: int) -> None:
        start, crc = offset, 0
        while True:
            record = self._read_record(offset)
            if record is None:
                return
            opcode, body = record
            if opcode == Opcode.FOOTER:
                self._footer(body, offset, start, crc)
                return
            if opcode not in _SUMMARY:
                self._problem("malformed", offset, f"record at byte {offset}: opcode 0x{opcode:02x} in the summary section")
                return
            crc = crc32(body, crc32(struct.pack("<BQ", opcode, len(body)), crc))
            offset += _PREFIX + len(body)

    def _footer(self, body: bytes, offset: int, summary_start: int, crc: int) -> None:
        if len(body) != 20:
            self._problem("malformed", offset, f"the footer at byte {offset} has {len(body)} bytes, not 20")
            return
        stored_start, offset_start, stored_crc = struct.unpack("<QQI", body)
        crc = crc32(struct.pack("<BQQQ", Opcode.FOOTER, 20, stored_start, offset_start), crc)
        if stored_start not in (0, summary_start) or stored_crc != crc:
            self._problem("corrupt", offset, "the summary section does not match the footer's CRC")
        closing = self._file.read(len(MAGIC) + 1)
        if closing != MAGIC:
            kind = "truncated" if len(closing) < len(MAGIC) and MAGIC.startswith(closing) else "malformed"
            self._problem(kind, offset + _PREFIX + 20, "the file does not end with the MCAP closing magic bytes")
            return
        self.finished = True


def _decompress(compression: str, data: bytes, size: int) -> bytes:
    if size > MAX_CHUNK_BYTES:
        raise _Malformed(f"it claims {size} uncompressed bytes, more than a job log writes")
    if compression == "":
        out = data
    elif compression == "zstd":
        # The frame header's own size decides the allocation: check it before decompressing.
        try:
            declared = zstandard.frame_content_size(data)
            if declared != size:
                raise _Malformed("its zstd frame does not declare the chunk's size")
            out = zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
        except zstandard.ZstdError as exc:
            raise _Malformed(f"its zstd data does not decompress ({exc})") from None
    else:
        raise _Malformed(f"compression {compression!r} is not one a job log uses")
    if len(out) != size:
        raise _Malformed(f"it holds {len(out)} bytes, its header says {size}")
    return out
