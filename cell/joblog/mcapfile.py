"""A small MCAP writer for format 2: one chunk per flush, zstd at a chosen level, every CRC written.

mcap's own Writer compresses chunks with zstd's default level 3, which costs
about 10 ms of one core for a 848x480 colour + depth frame; level 1 costs about
3.4 ms for 6 % more bytes (bench/codecs.py). Image payloads are passed through
as they are (no copy into an intermediate buffer); compression, CRCs and
hashing run in native code that releases the GIL.

The file it writes is plain MCAP (header, schemas, channels, chunks with their
message indexes, data end with the data-section CRC, a summary with schemas,
channels, statistics and chunk indexes, footer with the summary CRC), so
Foxglove and the mcap tools read it.

A message may be marked as already compressed (format 2's PNG colour): zstd-1
over it would cost about 1 ms a frame for 3 % (synthetic cell) to 13 % (real
frame) fewer colour bytes, so it goes into a chunk of its own that is stored
uncompressed (compression ""). A chunk holds
consecutive messages only, so the file's order stays the log's order.
"""

from __future__ import annotations

import struct
from collections import defaultdict
from typing import BinaryIO

import zstandard
from isal.isal_zlib import crc32  # ISA-L's: 10x zlib's speed here, the same CRC-32, without the GIL
from mcap.opcode import Opcode

from cell.joblog.scan import MAGIC


def _string(text: str) -> bytes:
    data = text.encode("utf-8")
    return struct.pack("<I", len(data)) + data


def _record(opcode: int, body: bytes) -> bytes:
    return struct.pack("<BQ", opcode, len(body)) + body


class ChunkWriter:
    """Writes an MCAP file to `stream`; `chunked=False` writes each message as it comes, uncompressed."""

    def __init__(self, stream: BinaryIO, library: str, zstd_level: int = 1, chunked: bool = True):
        self._stream = stream
        self._chunked = chunked
        self._compressor = zstandard.ZstdCompressor(level=zstd_level)
        self._offset = 0
        self._data_crc = 0
        self._definitions: list[bytes] = []  # schema and channel records, repeated in the summary
        self._chunk_indexes: list[bytes] = []
        self._counts: dict[int, int] = defaultdict(int)
        self._start_ns: int | None = None
        self._end_ns = 0
        self._schemas = 0
        self._channels = 0
        self._reset_chunk()
        self._write(MAGIC)
        self._write(_record(Opcode.HEADER, _string("") + _string(library)))

    def _reset_chunk(self) -> None:
        self._compress = True  # whether the chunk in progress is zstd-compressed
        self._pieces: list[bytes] = []
        self._size = 0
        self._index: dict[int, list[tuple[int, int]]] = defaultdict(list)
        self._chunk_start = self._chunk_end = None

    def _write(self, data: bytes) -> None:
        self._stream.write(data)
        self._data_crc = crc32(data, self._data_crc)
        self._offset += len(data)

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        self._schemas += 1
        record = _record(Opcode.SCHEMA, struct.pack("<H", self._schemas) + _string(name) + _string(encoding)
                         + struct.pack("<I", len(data)) + data)
        self._definitions.append(record)
        self._write(record)
        return self._schemas

    def register_channel(self, topic: str, message_encoding: str, schema_id: int) -> int:
        self._channels += 1
        record = _record(Opcode.CHANNEL, struct.pack("<HH", self._channels, schema_id) + _string(topic)
                         + _string(message_encoding) + struct.pack("<I", 0))
        self._definitions.append(record)
        self._write(record)
        return self._channels

    def add_message(self, channel_id: int, log_time: int, data: bytes, publish_time: int, sequence: int,
                    compress: bool = True) -> None:
        """`compress=False`: `data` is compressed already; it goes into an uncompressed chunk."""
        head = struct.pack("<BQHIQQ", Opcode.MESSAGE, 22 + len(data), channel_id, sequence, log_time, publish_time)
        self._counts[channel_id] += 1
        if not self._chunked:
            self._write(head)
            self._write(data)
            self._start_ns = log_time if self._start_ns is None else min(self._start_ns, log_time)
            self._end_ns = max(self._end_ns, log_time)
            return
        if self._pieces and compress != self._compress:
            self._close_chunk()
        self._compress = compress
        self._index[channel_id].append((log_time, self._size))
        self._pieces += (head, data)
        self._size += len(head) + len(data)
        self._chunk_start = log_time if self._chunk_start is None else min(self._chunk_start, log_time)
        self._chunk_end = log_time if self._chunk_end is None else max(self._chunk_end, log_time)

    def flush(self) -> None:
        """Close the chunk in progress (if it holds a message) and hand everything to the stream."""
        if self._pieces:
            self._close_chunk()
        self._stream.flush()

    def _close_chunk(self) -> None:
        records = b"".join(self._pieces)
        crc = crc32(records)
        data, compression = (self._compressor.compress(records), "zstd") if self._compress else (records, "")
        start, end = self._chunk_start, self._chunk_end
        head = struct.pack("<QQQI", start, end, len(records), crc) + _string(compression) + struct.pack("<Q", len(data))
        chunk_offset = self._offset
        self._write(struct.pack("<BQ", Opcode.CHUNK, len(head) + len(data)) + head)
        self._write(data)
        chunk_length = self._offset - chunk_offset
        index_offsets = {}
        index_start = self._offset
        for channel_id, entries in self._index.items():
            index_offsets[channel_id] = self._offset
            body = struct.pack("<HI", channel_id, 16 * len(entries)) + b"".join(struct.pack("<QQ", t, o) for t, o in entries)
            self._write(_record(Opcode.MESSAGE_INDEX, body))
        offsets = b"".join(struct.pack("<HQ", c, o) for c, o in index_offsets.items())
        self._chunk_indexes.append(_record(Opcode.CHUNK_INDEX, struct.pack("<QQQQ", start, end, chunk_offset, chunk_length)
                                           + struct.pack("<I", len(offsets)) + offsets
                                           + struct.pack("<Q", self._offset - index_start) + _string(compression)
                                           + struct.pack("<QQ", len(data), len(records))))
        self._start_ns = start if self._start_ns is None else min(self._start_ns, start)
        self._end_ns = max(self._end_ns, end)
        self._reset_chunk()

    def finish(self) -> None:
        """The last chunk, the data end, the summary and the footer."""
        if self._pieces:
            self._close_chunk()
        self._write(_record(Opcode.DATA_END, struct.pack("<I", self._data_crc)))
        summary_start = self._offset
        counts = b"".join(struct.pack("<HQ", c, n) for c, n in sorted(self._counts.items()))
        statistics = _record(Opcode.STATISTICS, struct.pack("<QHIIIIQQ", sum(self._counts.values()), self._schemas,
                                                            self._channels, 0, 0, len(self._chunk_indexes),
                                                            self._start_ns or 0, self._end_ns)
                             + struct.pack("<I", len(counts)) + counts)
        summary = b"".join(self._definitions) + statistics + b"".join(self._chunk_indexes)
        footer_head = struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start, 0)
        crc = crc32(footer_head, crc32(summary))
        self._stream.write(summary + footer_head + struct.pack("<I", crc) + MAGIC)
        self._stream.flush()
